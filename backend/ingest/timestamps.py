"""Clock timestamps in a time column to elapsed seconds from the first row.

Accepted: ISO ``2024-03-05 10:02:00`` / ``2024-03-05T10:02`` (fast numpy path), ``05/03/2024
10:02``, ``05.03.2024 10:02:00``, ``03-05-24 10:02 PM`` (day or month first) and bare times of
day ``10:02[:00]``. Day-first versus month-first comes from the data when some day exceeds 12,
else from the ``date_order`` hint (``DMY``/``MDY``), else from which reading keeps time moving
forward; dotted dates (``05.03.2024``) are day-first; a still-ambiguous file is read day-first
with a warning. Bare times of day that drop by
more than 12 h are taken to cross midnight.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from datetime import datetime

import numpy as np

from backend.ingest.errors import IngestError

EXPECTED = (
    "a timestamp such as '2024-03-05 10:02:00', '2024-03-05T10:02', '05/03/2024 10:02', "
    "'05.03.2024 10:02:00' or a time of day '10:02:00'"
)

_ISO_RE = re.compile(r"^\d{4}-\d{2}-\d{2}[ T]\d{2}:\d{2}(:\d{2}(\.\d+)?)?$")
_DATE_TIME_RE = re.compile(
    r"^\s*(?P<a>\d{1,4})[./-](?P<b>\d{1,2})[./-](?P<c>\d{1,4})(?:[ T]+|,\s*)"
    r"(?P<H>\d{1,2}):(?P<M>\d{2})(?::(?P<S>\d{2}(?:[.,]\d+)?))?\s*(?P<ampm>[AaPp]\.?[Mm]\.?)?\s*$"
)
_TIME_RE = re.compile(
    r"^\s*(?P<H>\d{1,2}):(?P<M>\d{2})(?::(?P<S>\d{2}(?:[.,]\d+)?))?\s*(?P<ampm>[AaPp]\.?[Mm]\.?)?\s*$"
)

_DAY_S = 86400.0


@dataclass
class ClockTimes:
    """Elapsed seconds from the first row, the first row's datetime (None for bare times of day),
    which kind of clock it was, and any date order assumption made."""

    elapsed_s: np.ndarray
    start_time: datetime | None
    kind: str  # "datetime" or "time_of_day"
    date_order: str | None = None
    warnings: list[str] = field(default_factory=list)


def looks_like_clock(cell: str) -> bool:
    """Whether a cell reads as a timestamp or time of day (used to find where data starts)."""
    return bool(_ISO_RE.match(cell) or _DATE_TIME_RE.match(cell) or _TIME_RE.match(cell))


def is_time_of_day(cell: str) -> bool:
    """Whether a cell is a bare time of day (``10:02``, ``10:02:00``), no date."""
    return bool(_TIME_RE.match(cell.strip()))


def _fail(cell: str, line: int, column: str, why: str = "not a timestamp") -> IngestError:
    return IngestError(f"{why}: {cell!r}", line=line, column=column, expected=EXPECTED)


def _seconds_of_day(h: np.ndarray, m: np.ndarray, s: np.ndarray, ampm: list[str]) -> np.ndarray:
    h = h.copy()
    if any(ampm):
        pm = np.array([a[:1].lower() == "p" for a in ampm])
        am = np.array([a[:1].lower() == "a" for a in ampm])
        h = np.where(am & (h == 12), 0, h)
        h = np.where(pm & (h < 12), h + 12, h)
    return h * 3600.0 + m * 60.0 + s


def parse_clock(
    cells: list[str], lines: np.ndarray, column: str, date_order: str | None = None
) -> ClockTimes:
    """Parse a column of timestamp strings; errors name the line and column of the first bad cell."""
    cells = [c.strip() for c in cells]
    if all(_ISO_RE.match(c) for c in cells):
        try:
            dt = np.array(cells, dtype="datetime64[ms]")
        except ValueError:
            dt = None
        if dt is not None:
            elapsed = (dt - dt[0]).astype(np.float64) / 1e3
            return ClockTimes(elapsed, dt[0].astype("datetime64[us]").item(), "datetime")

    first = cells[0]
    if _TIME_RE.match(first):
        return _parse_time_of_day(cells, lines, column)
    return _parse_date_time(cells, lines, column, date_order)


def _match_all(regex: re.Pattern[str], cells: list[str], lines: np.ndarray,
               column: str) -> list[re.Match[str]]:
    matches: list[re.Match[str]] = []
    for i, c in enumerate(cells):
        m = regex.match(c)
        if m is None:
            raise _fail(cells[i], int(lines[i]), column)
        matches.append(m)
    return matches


def _hms(matches: list[re.Match[str]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    h = np.array([int(m["H"]) for m in matches], dtype=np.int64)
    mi = np.array([int(m["M"]) for m in matches], dtype=np.int64)
    s = np.array([float((m["S"] or "0").replace(",", ".")) for m in matches])
    ampm = [m["ampm"] or "" for m in matches]
    return h, mi, s, ampm


def _check_hms(h: np.ndarray, mi: np.ndarray, s: np.ndarray, cells: list[str], lines: np.ndarray,
               column: str, ampm: list[str]) -> None:
    hmax = np.where(np.array([bool(a) for a in ampm]), 12, 23)
    bad = (h > hmax) | (mi > 59) | (s >= 61)
    if bad.any():
        i = int(np.argmax(bad))
        raise _fail(cells[i], int(lines[i]), column, "invalid time of day")


def _parse_time_of_day(cells: list[str], lines: np.ndarray, column: str) -> ClockTimes:
    matches = _match_all(_TIME_RE, cells, lines, column)
    h, mi, s, ampm = _hms(matches)
    _check_hms(h, mi, s, cells, lines, column, ampm)
    sod = _seconds_of_day(h, mi, s, ampm)
    step = np.diff(sod)
    rollover = np.concatenate([[0.0], np.cumsum(np.where(step < -_DAY_S / 2, _DAY_S, 0.0))])
    t = sod + rollover
    return ClockTimes(t - t[0], None, "time_of_day")


def _to_datetime64(y: np.ndarray, mo: np.ndarray, d: np.ndarray) -> np.ndarray:
    months = (y - 1970) * 12 + (mo - 1)
    return months.astype("datetime64[M]").astype("datetime64[D]") + (d - 1).astype("timedelta64[D]")


def _parse_date_time(
    cells: list[str], lines: np.ndarray, column: str, date_order: str | None
) -> ClockTimes:
    matches = _match_all(_DATE_TIME_RE, cells, lines, column)
    a = np.array([int(m["a"]) for m in matches], dtype=np.int64)
    b = np.array([int(m["b"]) for m in matches], dtype=np.int64)
    c = np.array([int(m["c"]) for m in matches], dtype=np.int64)
    h, mi, s, ampm = _hms(matches)
    _check_hms(h, mi, s, cells, lines, column, ampm)
    sod = _seconds_of_day(h, mi, s, ampm)
    warnings: list[str] = []

    year_first = np.array([len(m["a"]) == 4 for m in matches])
    if year_first.any() and not year_first.all():
        i = int(np.argmax(year_first != year_first[0]))
        raise _fail(cells[i], int(lines[i]), column, "timestamp format changes")
    if year_first[0]:
        candidates = {"YMD": (a, b, c)}
    else:
        year = np.where(c < 100, c + 2000, c)
        candidates = {"DMY": (year, b, a), "MDY": (year, a, b)}
        if date_order:
            order = date_order.strip().upper()
            if order not in candidates:
                raise IngestError(
                    f"unknown date order {date_order!r}", field="date_order", expected="DMY or MDY"
                )
            candidates = {order: candidates[order]}
        else:
            if (a > 12).any() and (b > 12).any():
                i = int(np.argmax(b > 12))
                raise _fail(cells[i], int(lines[i]), column, "day and month cannot both exceed 12")
            if (a > 12).any():
                candidates = {"DMY": candidates["DMY"]}
            elif (b > 12).any():
                candidates = {"MDY": candidates["MDY"]}

    results: dict[str, np.ndarray] = {}
    for order, (y, mo, d) in candidates.items():
        bad = (mo < 1) | (mo > 12) | (d < 1) | (d > 31)
        if not bad.any():
            days = _to_datetime64(y, mo, d)
            bad = days.astype("datetime64[M]") != ((y - 1970) * 12 + (mo - 1)).astype("datetime64[M]")
        if bad.any():
            if len(candidates) == 1:
                i = int(np.argmax(bad))
                raise _fail(cells[i], int(lines[i]), column, "invalid date")
            continue
        results[order] = days.astype("datetime64[ms]") + np.round(sod * 1e3).astype("timedelta64[ms]")
    if not results:
        raise _fail(cells[0], int(lines[0]), column, "invalid date")

    if len(results) == 1:
        order = next(iter(results))
    else:
        forward = [o for o, dt in results.items() if (np.diff(dt).astype(np.int64) >= 0).all()]
        same = np.array_equal(results["DMY"] - results["DMY"][0], results["MDY"] - results["MDY"][0])
        if len(forward) == 1 and not same:
            order = forward[0]
        elif re.match(r"^\s*\d{1,2}\.\d{1,2}\.", cells[0]):
            order = "DMY"  # dotted dates are day-first wherever they are written
        else:
            order = "DMY"
            warnings.append(
                "day and month order is ambiguous; read as day-first (DMY): give date_order to change"
            )
    dt = results[order]
    elapsed = (dt - dt[0]).astype(np.float64) / 1e3
    return ClockTimes(elapsed, dt[0].astype("datetime64[us]").item(), "datetime", order, warnings)
