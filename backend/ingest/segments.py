"""Segments: the stretches of a log run at one rate, for tests that step the rate.

A new segment starts at a point whose (gap-filled) rate differs from the current segment's
level (the median of its first ``LEVEL_POINTS`` points, 10) by more than
``SEGMENT_TOLERANCE`` (2 %) and whose next ``PERSISTENCE - 1`` points do too, on the same
side: a step the pump holds, not a one-sample blip (that is the ``rate_change`` flag's
business). A log with a rate from the metadata, or a steady rate
column, is one segment.

Each segment has its own K0: the first segment keeps the experiment's baseline rule (K0
given, baseline window, or the first 3 valid points); each later one takes the median K of
its own first 3 valid points (finite K, not over the pressure limit, not a spike), so its
``k_over_k0_segment`` starts near 1 after the step. Pore volumes and time continue across
segments, unchanged.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

SEGMENT_TOLERANCE = 0.02
PERSISTENCE = 3
LEVEL_POINTS = 10
BASELINE_POINTS = 3


@dataclass
class Segment:
    """One constant-rate stretch: points ``[start, stop)`` of the log."""

    index: int
    start: int
    stop: int
    n_points: int
    t_start_s: float
    t_end_s: float
    pvi_start: float
    pvi_end: float
    rate_m3_s: float
    k0_m2: float | None
    k0_source: str
    final_k_over_k0: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready, with lab units (rate in cm3/h, K0 in mD) added."""
        d = asdict(self)
        d["rate_cm3_h"] = self.rate_m3_s * 3.6e9
        d["k0_md"] = None if self.k0_m2 is None else self.k0_m2 / 9.8692e-16
        return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in d.items()}


def segment_starts(rate: np.ndarray) -> list[int]:
    """First index of each segment (always 0) by the module's rule; ``rate`` without gaps.

    The current segment's level is the median of its first ``LEVEL_POINTS`` points, so the
    search is linear in the log's length (a 100,000-point log with one rate: one pass).
    """
    starts = [0]
    window = np.ones(PERSISTENCE)
    begin = 0
    while rate.size - begin > PERSISTENCE:
        level = float(np.median(rate[begin : begin + LEVEL_POINTS]))
        tol = SEGMENT_TOLERANCE * abs(level)
        rest = rate[begin + 1 :] - level
        above = np.convolve(rest > tol, window, mode="valid") == PERSISTENCE
        below = np.convolve(rest < -tol, window, mode="valid") == PERSISTENCE
        hits = np.flatnonzero(above | below)
        if not hits.size:
            break
        begin = begin + 1 + int(hits[0])
        starts.append(begin)
    return starts


def split_segments(
    time_s: np.ndarray,
    pvi: np.ndarray,
    rate: np.ndarray,
    k_m2: np.ndarray,
    valid: np.ndarray,
    first_k0: tuple[float, str],
) -> tuple[list[Segment], np.ndarray, np.ndarray]:
    """Segments, the segment index of every point, and K/K0 with each segment's own K0.

    ``valid`` marks points whose K may set a baseline; ``first_k0`` is the experiment's K0
    and how it was found (the first segment keeps it).
    """
    starts = segment_starts(rate)
    bounds = list(zip(starts, [*starts[1:], rate.size]))
    index = np.empty(rate.size, dtype=np.int32)
    ratio = np.full(rate.size, np.nan)
    segments = []
    k0: float | None                   # None: no valid point sets the segment's baseline
    for j, (a, b) in enumerate(bounds):
        index[a:b] = j
        if j == 0:
            k0, source = first_k0
        else:
            base = np.flatnonzero(valid[a:b])[:BASELINE_POINTS] + a
            k0 = float(np.median(k_m2[base])) if base.size else None
            source = (f"median of the segment's first {base.size} valid points" if base.size
                      else "no valid point in the segment")
        final = None
        if k0 is not None:
            ratio[a:b] = k_m2[a:b] / k0
            finite = np.flatnonzero(np.isfinite(ratio[a:b]))
            final = float(ratio[a + finite[-1]]) if finite.size else None
        segments.append(Segment(
            index=j, start=a, stop=b, n_points=b - a, t_start_s=float(time_s[a]),
            t_end_s=float(time_s[b - 1]), pvi_start=float(pvi[a]), pvi_end=float(pvi[b - 1]),
            rate_m3_s=float(np.median(rate[a:b])), k0_m2=k0, k0_source=source,
            final_k_over_k0=final))
    return segments, index, ratio
