"""Starting points for fits, read off the data: final plateau and how long the decline takes.

Good starts matter: (21) has shallow valleys (tau and T trade off), so the fitter screens several
starts and polishes the best. Each proposer returns a list of partial parameter dicts, best first;
spans are measured from the detected onset of the decline (proposed as ``t_onset``, used when that
parameter is free).
"""

from __future__ import annotations

import numpy as np

from worker.models.conditions import pore_volumes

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


def _elapsed_after_onset(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    shape = DeclineShape(x, y)
    s = np.clip(x - shape.x_onset, 0.0, None)
    return s, np.clip(y, 1e-6, None), shape.x_onset


def _rate_through_origin(s: np.ndarray, z: np.ndarray) -> float:
    """Least-squares slope of ``z = C s`` (floored at a small positive value)."""
    denominator = float(np.sum(s * s))
    slope = float(np.sum(s * z)) / denominator if denominator > 0.0 else 0.0
    span = float(np.max(s)) or 1.0
    return max(slope, 1e-3 / span)


def diagnostic_starts(transform):
    """Starts for Civan's diagnostic forms ``transform(y) = C s``, from a slope through 0."""

    def propose(x: np.ndarray, y: np.ndarray) -> list[dict[str, float]]:
        s, ys, onset = _elapsed_after_onset(x, y)
        rate = _rate_through_origin(s, transform(ys))
        return [{"rate": f * rate, "t_onset": onset} for f in (1.0, 0.5, 2.0)]

    return propose


def civan_power_law_starts(x: np.ndarray, y: np.ndarray) -> list[dict[str, float]]:
    """Plateau ``(1 - theta_inf)^3`` from the final level; ``t_dep`` from the half-way time."""
    shape = DeclineShape(x, y)
    theta = float(np.clip(1.0 - shape.k_fin_ratio ** (1.0 / 3.0), 1e-3, 0.99))
    half = shape.elapsed_at(0.5)
    return [{"theta_inf": theta, "t_dep": f * half, "t_onset": shape.x_onset}
            for f in (1.0, 0.4, 2.5)]


def _pv_span(x, y, conditions, x_unit):
    tau = np.asarray(pore_volumes(np.asarray(x, dtype=float), x_unit, conditions))
    shape = DeclineShape(tau, y)
    tau_end = max(float(np.max(tau)) - shape.x_onset, 1e-6)
    return tau, shape, tau_end


def deep_bed_starts(x, y, *, conditions, x_unit) -> list[dict[str, float]]:
    """For a few filtration lengths ``1/lam``, the ``c_in`` that gives the final level when the
    mean deposit ``phi0 c_in tau (1 - exp(-lam L))`` fills ``1 - K^(1/3)`` of the pore space."""
    _, shape, tau_end = _pv_span(x, y, conditions, x_unit)
    filled = 1.0 - shape.k_fin_ratio ** (1.0 / 3.0)
    onset = shape.x_onset if x_unit == "PV" else shape.x_onset * conditions.seconds_per_pore_volume
    starts = []
    for lam_l in (1.0, 4.0, 0.2, 15.0):
        c_in = filled / (tau_end * (1.0 - np.exp(-lam_l)))
        starts.append({"lam": lam_l / conditions.length_m, "c_in": float(np.clip(c_in, 1e-7, 0.4)),
                       "t_onset": onset})
    return starts


def wang_civan_starts(x, y, *, conditions, x_unit, c_in=0.05, k_p=500.0):
    """A small grid of starts built from the lowest level ``y_min`` and the time ``tau_min`` from
    the onset of the decline to it: the surface deposit fills a fraction ``A`` of the pore space
    by ``tau_min``; throat plugs give the rest of the drop (``f_p = y_min/(1 - A)^3``);
    entrainment starts at ``phi = f phi0`` (``v_cr = u/(f phi0)``) and is weak or strong
    (``beta phi0 L`` = 200 or 2000). A last start has no entrainment (monotone curves).
    Dimensionless rates are converted to the model's units with the conditions."""
    tau, shape, tau_end = _pv_span(x, y, conditions, x_unit)
    order = np.argsort(tau)
    ts, ys = tau[order], np.clip(y[order], 1e-4, None)
    i_min = int(np.argmin(ys))
    onset = min(shape.x_onset, float(ts[i_min]))
    tau_min = max(float(ts[i_min]) - onset, 0.05 * tau_end, 1e-3)
    y_min = float(ys[i_min])
    phi0, length = conditions.porosity, conditions.length_m
    u = conditions.darcy_velocity
    t_pv = phi0 * length / u
    onset_x = onset if x_unit == "PV" else onset * conditions.seconds_per_pore_volume
    starts = []
    grid = [(a, f, b) for a in (0.02, 0.06) for f in (0.995, 0.97) for b in (200.0, 2000.0)]
    for filled, frac, b_e in grid + [(0.1, 0.5, 0.0)]:
        a_s = filled / (c_in * tau_min)
        drop = y_min / (1.0 - filled) ** 3
        theta_p = max(-np.log(min(drop, 0.95)), 0.05) / max(k_p, 1.0)
        g_p = theta_p * phi0 / (c_in * tau_min)
        starts.append({
            "alpha": a_s / t_pv,
            "gamma": g_p / (phi0 * length),
            "beta": b_e / (phi0 * length),
            "v_cr": u / (frac * phi0),
            "t_onset": onset_x,
        })
    return starts
