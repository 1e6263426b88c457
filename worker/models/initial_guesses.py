"""Starting points for fits, read off the data: final plateau and how long the decline takes.

Good starts matter: (21) has shallow valleys (tau and T trade off), so the fitter screens several
starts and polishes the best. Each proposer returns a list of partial parameter dicts, best first;
spans are measured from the detected onset of the decline (proposed as ``t_onset``, used when that
parameter is free).
"""

from __future__ import annotations

import numpy as np

# Plateau estimates are clipped here: a final level of ~1 means "no decline seen yet", and a start
# at exactly 1 would make every other parameter invisible to the optimiser.
_K_GUESS_RANGE = (0.005, 0.95)
# Resistance increase taken as the visible start of the decline.
_ONSET_FRACTION = 0.02


class DeclineShape:
    """Level and timing of a declining K/K_init curve, from a lightly smoothed copy of the data."""

    def __init__(self, x: np.ndarray, y: np.ndarray) -> None:
        order = np.argsort(x, kind="stable")
        xs, ys = x[order], y[order]
        n = xs.size
        tail = max(3, n // 20)
        self.x_start = float(xs[0])
        self.x_span = float(xs[-1] - xs[0]) or 1.0
        self.k_fin_ratio = float(np.clip(np.median(ys[-tail:]), *_K_GUESS_RANGE))
        window = max(1, n // 50)
        kernel = np.ones(window) / window
        self._y = np.convolve(ys, kernel, mode="valid")
        self._x = np.convolve(xs, kernel, mode="valid")
        self.x_onset = self._first_x_at(_ONSET_FRACTION, default=self.x_start)

    def _first_x_at(self, fraction: float, default: float) -> float:
        """First x at which the resistance increase ``(1/y - 1)/(1/k - 1)`` reaches ``fraction``."""
        level = 1.0 / (1.0 + fraction * (1.0 / self.k_fin_ratio - 1.0))
        below = np.nonzero(self._y <= level)[0]
        return float(self._x[below[0]]) if below.size else default

    def elapsed_at(self, fraction: float) -> float:
        """x - onset when the resistance increase reaches ``fraction``; the rest of the data's
        span when it never gets there."""
        x_end = self.x_start + self.x_span
        elapsed = self._first_x_at(fraction, default=x_end) - self.x_onset
        return max(elapsed, 1e-3 * self.x_span)


def slim_tube_starts(x: np.ndarray, y: np.ndarray) -> list[dict[str, float]]:
    """(21): the resistance increase is half way at about ``(T + tau)/2``; split that total
    between T and tau in a few ratios (long tube first, as slim-tube data usually are)."""
    shape = DeclineShape(x, y)
    total = 2.0 * shape.elapsed_at(0.5)
    return [
        {"k_fin_ratio": shape.k_fin_ratio, "T": (1.0 - r) * total, "tau": r * total,
         "t_onset": shape.x_onset}
        for r in (0.15, 0.5, 0.85)
    ]


def long_tube_starts(x: np.ndarray, y: np.ndarray) -> list[dict[str, float]]:
    """(22): the resistance increase grows linearly in time, so it is half way at ``T/2``."""
    shape = DeclineShape(x, y)
    half = shape.elapsed_at(0.5)
    return [
        {"k_fin_ratio": shape.k_fin_ratio, "T": 2.0 * half, "t_onset": shape.x_onset},
        {"k_fin_ratio": shape.k_fin_ratio, "T": shape.elapsed_at(0.95), "t_onset": shape.x_onset},
    ]


def single_cell_starts(x: np.ndarray, y: np.ndarray) -> list[dict[str, float]]:
    """(15): the decline is half way at ``tau/2``."""
    shape = DeclineShape(x, y)
    tau = 2.0 * shape.elapsed_at(0.5)
    return [
        {"k_fin_ratio": shape.k_fin_ratio, "tau": f * tau, "t_onset": shape.x_onset}
        for f in (1.0, 0.5, 2.0)
    ]
