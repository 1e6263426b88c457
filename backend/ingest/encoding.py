"""Bytes of an upload to text: BOMs, UTF-8, UTF-16 without BOM, then cp1252/latin-1.

A text that still holds NUL bytes or more than 1 % control characters is not a log in any
encoding we read and is refused with status 415.
"""

from __future__ import annotations

import codecs
import re

from backend.ingest.errors import UNSUPPORTED_MEDIA, IngestError

_BOMS = (
    (codecs.BOM_UTF32_LE, "utf-32"),
    (codecs.BOM_UTF32_BE, "utf-32"),
    (codecs.BOM_UTF8, "utf-8-sig"),
    (codecs.BOM_UTF16_LE, "utf-16"),
    (codecs.BOM_UTF16_BE, "utf-16"),
)
_CONTROL_RE = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")


def _unreadable(why: str) -> IngestError:
    return IngestError(
        f"unreadable encoding: {why}",
        field="file",
        expected="a text file in UTF-8, UTF-16 (with BOM) or Windows-1252/Latin-1",
        status_code=UNSUPPORTED_MEDIA,
    )


def decode(raw: bytes) -> tuple[str, str]:
    """(text, encoding name) of an upload; raises IngestError 415 for binary or undecodable bytes."""
    text: str | None = None
    encoding = ""
    for bom, name in _BOMS:
        if raw.startswith(bom):
            try:
                text, encoding = raw.decode(name), name
            except UnicodeDecodeError:
                raise _unreadable(f"bytes are not valid {name} after its byte order mark") from None
            break
    # UTF-16 without a BOM first: ASCII in UTF-16 is also valid (NUL-riddled) UTF-8.
    if text is None and len(raw) >= 4 and len(raw) % 2 == 0:
        half = len(raw) // 2
        for name, zeros in (("utf-16-le", raw[1::2]), ("utf-16-be", raw[0::2])):
            if zeros.count(0) > 0.4 * half:
                try:
                    text, encoding = raw.decode(name), name
                except UnicodeDecodeError:
                    continue
                break
    if text is None:
        try:
            text, encoding = raw.decode("utf-8"), "utf-8"
        except UnicodeDecodeError:
            text = None
    if text is None:
        try:
            text, encoding = raw.decode("cp1252"), "cp1252"
        except UnicodeDecodeError:
            text, encoding = raw.decode("latin-1"), "latin-1"
    text = text.lstrip("\ufeff").rstrip("\x1a")
    if "\x00" in text:
        raise _unreadable("the file holds NUL bytes (binary data?)")
    n_control = len(_CONTROL_RE.findall(text))
    if n_control and n_control > 0.01 * len(text):
        raise _unreadable("the file holds control characters (binary data?)")
    return text, encoding
