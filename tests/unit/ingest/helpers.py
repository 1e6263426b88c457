"""Small builders shared by the ingest tests."""

from __future__ import annotations

import pytest

from backend.ingest.errors import IngestError


def csv_bytes(*lines: str, encoding: str = "utf-8", newline: str = "\n") -> bytes:
    """Join lines into an upload."""
    return (newline.join(lines) + newline).encode(encoding)


def raises_ingest(fn, *args, **kwargs) -> IngestError:
    """Call fn and return the IngestError it must raise."""
    with pytest.raises(IngestError) as info:
        fn(*args, **kwargs)
    return info.value
