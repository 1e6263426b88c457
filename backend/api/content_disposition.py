"""``Content-Disposition: attachment`` for any file name (RFC 6266 with RFC 5987 encoding).

HTTP headers are Latin-1, so a name such as ``данные-τ.csv`` cannot go in ``filename="..."``
as it is. The header carries an ASCII fallback in ``filename`` (other characters, quotes,
backslashes and controls replaced by ``_``) and the exact name, UTF-8 percent-encoded, in
``filename*``, which every current browser prefers.
"""

from __future__ import annotations

import re
from urllib.parse import quote

_NOT_SAFE_ASCII = re.compile(r'[^\x20-\x7e]|["\\]')


def attachment(filename: str) -> str:
    """The header value that offers ``filename`` for download."""
    name = filename.replace("/", "_").replace("\\", "_") or "download"
    fallback = _NOT_SAFE_ASCII.sub("_", name)
    if fallback == name:
        return f'attachment; filename="{name}"'
    return f"attachment; filename=\"{fallback}\"; filename*=UTF-8''{quote(name, safe='')}"
