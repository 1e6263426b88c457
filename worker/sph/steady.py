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
oscillation passes only once its peak-to-peak amplitude is within the tolerance.

The spread alone cannot see a drift slower than the tolerance per window: it measures the
change over the window, not where a series will end. A run's series ends on a tail
``a exp(-t/T)`` of its slowest mode, whose slope times ``T`` is exactly the change still to
come. So where the run knows that time constant (``relaxation_time``: the drive's
``settling_time``, :mod:`worker.sph.drive`), the least-squares slope of ``K`` over the
window, times ``relaxation_time``, must be within the tolerance too (the drift test). On
the Morris lattice under the rate drive (a 31 ms pole) it moves the stop at 0.5 % from
7.9 to 10.5 ms, where 0.35 % is still to come (0.42 % at 7.9 ms). It is exact only on a
single exponential: where a faster mode of the other sign still flattens the window, it
reads less than is to come (a wide cell, docs/sph-validation.md, "Steady mode's drift
test"), and a mode slower than ``relaxation_time`` is invisible to it.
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


def drift(t: np.ndarray, values: np.ndarray, relaxation_time: float) -> float:
    """``|slope| relaxation_time / |mean|`` of the least-squares line through ``(t, values)``:
    the change still to come if the series is on an exponential tail of that time constant
    (0 without a time constant or with fewer than two distinct times)."""
    if relaxation_time <= 0.0 or values.size < 2 or not float(np.ptp(t)) > 0.0:
        return 0.0
    mean = abs(float(values.mean()))
    if not mean > 0.0:
        return float("inf")
    tc = t - t.mean()
    slope = float((tc * (values - values.mean())).sum() / (tc * tc).sum())
    return abs(slope) * relaxation_time / mean


@dataclass(frozen=True)
class SteadyVerdict:
    levelled: bool
    window_start: float          # injection time at which the window starts, s
    samples: int
    K_spread: float
    deposit_spread: float | None
    K_drift: float = 0.0         # |slope| relaxation_time / |mean| over the window (0: no test)


@dataclass(frozen=True)
class SteadyCriterion:
    """The levelled-off test on a run's series (see the module docstring)."""

    tolerance: float = 0.01
    window: float = 0.25
    min_time: float = 0.0
    with_deposits: bool = False
    relaxation_time: float = 0.0     # s; the drift test's time constant (0: spread only)

    def judge(self, t: np.ndarray, K: np.ndarray, deposits: np.ndarray) -> SteadyVerdict:
        """The verdict on samples ``(t, K, deposits)`` in time order (injection times)."""
        t_now = float(t[-1]) if t.size else 0.0
        start = (1.0 - self.window) * t_now
        first = int(np.searchsorted(t, start, side="left"))
        tail_K = K[first:]
        tail_d = deposits[first:]
        k_spread = spread(tail_K)
        d_spread = spread(tail_d) if self.with_deposits else None
        finite = bool(np.isfinite(tail_K).all())
        k_drift = drift(t[first:], tail_K, self.relaxation_time) if finite else float("inf")
        ok = (t_now > 0 and t_now >= self.min_time and tail_K.size >= MIN_SAMPLES
              and finite and k_spread <= self.tolerance and k_drift <= self.tolerance)
        if d_spread is not None:                  # i.e. with_deposits
            ok = ok and bool((tail_d > 0).all()) and d_spread <= self.tolerance
        return SteadyVerdict(bool(ok), start, int(tail_K.size), k_spread, d_spread, k_drift)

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
