"""CSV lines from orjson's text of 2-D arrays, assembled in compiled code (numba).

orjson writes a rows x columns array as ``[[a,b],[c,d]]`` (NaN as ``null``) at native speed.
One pass over those bytes here makes the CSV lines, putting the rows of several such
blocks (an integer block beside a float block) side by side, instead of a Python step per
row.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.typed import List

_CLOSE, _COMMA, _NL = ord("]"), ord(","), ord("\n")


@njit(cache=True, nogil=True)  # the GIL is free for other requests meanwhile
def _rows(texts, total: int) -> np.ndarray:  # noqa: ANN001  # pragma: no cover - compiled
    """The rows of each ``[[...],[...]]`` text, side by side, as CSV lines."""
    out = np.empty(total, dtype=np.uint8)
    k = len(texts)
    pos = np.full(k, 2, dtype=np.int64)  # after "[["
    first = texts[0]
    n = 0
    while pos[0] < first.size - 1:
        for b in range(k):
            text = texts[b]
            i = pos[b]
            j = i
            while text[j] != _CLOSE:
                j += 1
            out[n:n + j - i] = text[i:j]
            n += j - i
            pos[b] = j + 3  # past "],["
            out[n] = _COMMA if b < k - 1 else _NL
            n += 1
    return out[:n]


def rows_side_by_side(texts: list[bytes]) -> bytes:
    """CSV lines from orjson texts of non-empty 2-D arrays with the same number of rows
    (a ``null``, orjson's NaN, becomes an empty cell)."""
    texts = [t.replace(b"null", b"") if b"null" in t else t for t in texts]
    arrays = List([np.frombuffer(t, dtype=np.uint8) for t in texts])
    return _rows(arrays, sum(len(t) for t in texts)).tobytes()
