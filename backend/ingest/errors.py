"""The one exception ingestion raises, shaped for the API's ``{"detail": ...}`` body."""

from __future__ import annotations

from typing import Any

#: Status codes: 422 for content the service understood but cannot accept (this includes an
#: empty upload: the request itself was well formed, its content is not a log), 415 for bytes
#: that are not text in any encoding we read.
UNPROCESSABLE = 422
UNSUPPORTED_MEDIA = 415


class IngestError(Exception):
    """A rejected upload or metadata value, saying where (field / line / column) and what was expected.

    ``line`` is the 1-based line number in the uploaded file (after decoding; CR, LF and CRLF
    each end a line). ``errors`` holds every problem when there were several (metadata
    validation); the first one is also in ``message``/``field``.
    """

    def __init__(
        self,
        message: str,
        *,
        field: str | None = None,
        line: int | None = None,
        column: str | None = None,
        expected: str | None = None,
        status_code: int = UNPROCESSABLE,
        errors: list[dict[str, Any]] | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        self.line = line
        self.column = column
        self.expected = expected
        self.status_code = status_code
        self.errors = errors

    def to_detail(self) -> dict[str, Any]:
        """JSON-ready detail: message, field, line, column, expected (Nones left out), plus
        ``errors`` when there was more than one problem."""
        detail: dict[str, Any] = {"message": self.message}
        for key in ("field", "line", "column", "expected"):
            value = getattr(self, key)
            if value is not None:
                detail[key] = value
        if self.errors and len(self.errors) > 1:
            detail["errors"] = self.errors
        return detail

    def __str__(self) -> str:
        where = []
        if self.line is not None:
            where.append(f"line {self.line}")
        if self.column is not None:
            where.append(f"column {self.column!r}")
        if self.field is not None:
            where.append(f"field {self.field!r}")
        text = self.message
        if where:
            text = f"{text} ({', '.join(where)})"
        if self.expected:
            text = f"{text}; expected {self.expected}"
        return text
