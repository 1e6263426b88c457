"""Missing-value markers: what a lab export writes where a sample was dropped.

An empty cell, ``NaN``, ``n/a``, ``NA``, ``-``, ``--``, ``---``, ``#N/A``, ``null`` (any case,
surrounding spaces ignored) in a numeric column is a missing value, not an error: the point
is kept, flagged ``missing_value`` and left out of K and of fits. Any other token that is not
a number (``7O1``) is still refused, naming its line and column.

Missing elapsed times are filled by linear interpolation between the neighbouring logged
times (extrapolated with the neighbouring step at either end), so every point keeps its place
in the series; the point is flagged all the same.
"""

from __future__ import annotations

import numpy as np

MARKERS = frozenset({"", "nan", "n/a", "na", "n.a.", "-", "--", "---", "#n/a", "#na", "null"})
#: As shown in messages and docs.
MARKERS_TEXT = "an empty cell, NaN, n/a, NA, -, --, ---, #N/A, null"


def is_missing(cell: str) -> bool:
    """Whether a cell (as written) is a missing-value marker."""
    return cell.strip().strip('"').strip().lower() in MARKERS


def fill_time(time: np.ndarray) -> np.ndarray:
    """Elapsed times with NaN gaps filled linearly by index (ends extrapolated by the nearest
    step); a copy, or the input when nothing is missing. Needs two finite times."""
    gaps = np.isnan(time)
    if not gaps.any():
        return time
    idx = np.arange(time.size, dtype=np.float64)
    known = np.flatnonzero(~gaps)
    out = np.interp(idx, idx[known], time[known])
    if known.size >= 2:
        before, after = idx < known[0], idx > known[-1]
        first_step = (time[known[1]] - time[known[0]]) / (known[1] - known[0])
        last_step = (time[known[-1]] - time[known[-2]]) / (known[-1] - known[-2])
        out[before] = time[known[0]] + first_step * (idx[before] - known[0])
        out[after] = time[known[-1]] + last_step * (idx[after] - known[-1])
    return out


def hold_rate(rate: np.ndarray) -> np.ndarray:
    """A rate series with NaN gaps filled by the last logged rate (the first logged one before
    it): a pump's setting holds until it is changed. For pore volumes only, never for K."""
    gaps = np.isnan(rate)
    if not gaps.any() or gaps.all():
        return rate
    idx = np.where(~gaps, np.arange(rate.size), 0)
    np.maximum.accumulate(idx, out=idx)
    out = rate[idx]
    first = int(np.argmax(~gaps))
    out[:first] = rate[first]
    return out
