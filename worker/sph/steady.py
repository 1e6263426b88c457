"""Steady mode: stop a run once its permeability (and deposit count) has levelled off.

A user asking for "the permeability of this geometry", or for the plateau of a deposition
run (the paper's region III), should not have to guess ``t_end``. With ``stop_when_steady``
the loop asks a :class:`SteadyCriterion` after every series sample whether the run has
levelled off; ``t_end`` stays the ceiling.

Criterion: over the trailing window, the last ``window`` fraction of the injection time so
far (at least :data:`MIN_SAMPLES` samples and ``min_time`` into the run), the spread
``(max - min) / |mean|`` of ``K`` is at most ``tolerance``; in a deposition run the deposit
count's spread is too, and the window must hold deposits throughout (region I, before the
front deposits, is flat but not the plateau).

Why a window that grows with the run: a series approaching its limit as ``1 - exp(-t/T)``
changes by ``exp(-3x/4) (1 - exp(-x/4))`` over the last quarter at ``x = t / T``, which is
larger than what it still has to go, ``exp(-x)``, whenever ``x > 1.1``: when the criterion
is met the remaining change is below the tolerance. A rise from rest (``K`` proportional to
``t``, a flow starting up) has a spread of 0.29 over the window whatever its slope, and an
oscillation passes only once its peak-to-peak amplitude is within the tolerance. What the
criterion cannot see is a drift slower than the tolerance per window: it measures the
change over the window, not where a series will end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Fewest samples in the window before the criterion may pass (a window of 2-3 samples
#: could fall between two peaks of a ripple).
MIN_SAMPLES = 8


def spread(values: np.ndarray) -> float:
    """``(max - min) / |mean|`` (infinite for an empty or zero-mean series)."""
    if values.size == 0:
        return float("inf")
    mean = abs(float(values.mean()))
    return float((values.max() - values.min()) / mean) if mean > 0 else float("inf")


@dataclass(frozen=True)
class SteadyVerdict:
    levelled: bool
    window_start: float          # injection time at which the window starts, s
    samples: int
    K_spread: float
    deposit_spread: float | None


@dataclass(frozen=True)
class SteadyCriterion:
    """The levelled-off test on a run's series (see the module docstring)."""

    tolerance: float = 0.01
    window: float = 0.25
    min_time: float = 0.0
    with_deposits: bool = False

    def judge(self, t: np.ndarray, K: np.ndarray, deposits: np.ndarray) -> SteadyVerdict:
        """The verdict on samples ``(t, K, deposits)`` in time order (injection times)."""
        t_now = float(t[-1]) if t.size else 0.0
        start = (1.0 - self.window) * t_now
        first = int(np.searchsorted(t, start, side="left"))
        tail_K = K[first:]
        tail_d = deposits[first:]
        k_spread = spread(tail_K)
        d_spread = spread(tail_d) if self.with_deposits else None
        ok = (t_now > 0 and t_now >= self.min_time and tail_K.size >= MIN_SAMPLES
              and np.isfinite(tail_K).all() and k_spread <= self.tolerance)
        if d_spread is not None:                  # i.e. with_deposits
            ok = ok and bool((tail_d > 0).all()) and d_spread <= self.tolerance
        return SteadyVerdict(bool(ok), start, int(tail_K.size), k_spread, d_spread)

    def judge_rows(self, rows: list[tuple[float, ...]], t_col: int, K_col: int,
                   dep_col: int) -> SteadyVerdict:
        """The verdict on a recorder's rows (in time order), converting only the window."""
        if not rows or rows[-1][t_col] <= 0:      # empty, or still in the spin-up
            return SteadyVerdict(False, 0.0, 0, float("inf"), None)
        start = (1.0 - self.window) * rows[-1][t_col]
        k = len(rows)
        while k > 0 and rows[k - 1][t_col] >= start:
            k -= 1
        tail = np.array(rows[k:], dtype=float)
        return self.judge(tail[:, t_col], tail[:, K_col], tail[:, dep_col])
