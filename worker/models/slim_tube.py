"""Slim-tube up-scaling: closed form (21) and long-tube limit (22), as repaired in the spec.

The independent variable is unit-agnostic: seconds, or pore volumes injected (PV). ``tau``, ``T``
and ``t_onset`` share its unit; with PV and ``T`` fixed from the experiment, ``T = 1 PV`` (the
precipitate front moves with the interstitial velocity, so it crosses the tube in one pore volume).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from worker.models.arguments import require_positive

_LN2 = math.log(2.0)


def log_cosh(x: ArrayLike) -> np.ndarray:
    """``ln cosh(x)`` without overflow: ``|x| + log1p(exp(-2|x|)) - ln 2`` (exact identity)."""
    ax = np.abs(np.asarray(x, dtype=float))
    return ax + np.log1p(np.exp(-2.0 * ax)) - _LN2


def _log_cosh_and_tanh(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``ln cosh(u)`` and ``tanh(u)`` from one shared ``exp(-2|u|)`` (the fitter's hot path)."""
    au = np.abs(u)
    e = np.exp(-2.0 * au)
    return au + np.log1p(e) - _LN2, np.copysign((1.0 - e) / (1.0 + e), u)


def slim_tube(
    t: ArrayLike,
    k_fin_ratio: float,
    tau: float,
    T: float,
    alpha: float = 3.0,
    t_onset: float = 0.0,
) -> np.ndarray:
    """Mean K/K_init of the tube, (21): the harmonic mean of (15) over cells whose onset runs from
    ``t_onset`` to ``t_onset + T``, in closed form::

        1 / (1 + beta + beta tau / (2 alpha T) ln[cosh(a(2s/tau - 1)) / cosh(a(2(s - T)/tau - 1))])

    with ``s = t - t_onset`` and ``beta = (1/k_fin_ratio - 1)/2``. Limits: ``k_fin_ratio`` for
    ``s -> inf``; ``T -> 0`` gives the single cell (15); ``tau << T`` gives the long tube (22).

    Before onset (``s < 0``) the formula is used as it stands: it is smooth and tends to 1 as
    ``-s >> tau`` (at ``s = 0`` it is ``1 - O(beta tau/(2 alpha T) e^(-2 alpha))``, the early tail
    of (15)), which is what an unimpaired tube gives and keeps a fitted ``t_onset`` differentiable.
    """
    require_positive(k_fin_ratio=k_fin_ratio, tau=tau, T=T)
    s = np.asarray(t, dtype=float) - t_onset
    beta = 0.5 * (1.0 / k_fin_ratio - 1.0)
    u1 = alpha * (2.0 * s / tau - 1.0)
    u2 = alpha * (2.0 * (s - T) / tau - 1.0)
    c = beta * tau / (2.0 * alpha * T)
    return 1.0 / (1.0 + beta + c * (log_cosh(u1) - log_cosh(u2)))


def slim_tube_jacobian(
    t: np.ndarray,
    k_fin_ratio: float,
    tau: float,
    T: float,
    alpha: float = 3.0,
    t_onset: float = 0.0,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Values of (21) and their analytic partial derivatives with respect to every parameter.

    With ``y = 1/D``, ``dy/dp = -y^2 dD/dp`` and ``d ln cosh(u)/du = tanh(u)``.
    """
    require_positive(k_fin_ratio=k_fin_ratio, tau=tau, T=T)
    s = np.asarray(t, dtype=float) - t_onset
    beta = 0.5 * (1.0 / k_fin_ratio - 1.0)
    v1 = 2.0 * s / tau - 1.0
    v2 = v1 - 2.0 * T / tau
    lc1, th1 = _log_cosh_and_tanh(alpha * v1)
    lc2, th2 = _log_cosh_and_tanh(alpha * v2)
    ratio = lc1 - lc2
    c = beta * tau / (2.0 * alpha * T)
    y = 1.0 / (1.0 + beta + c * ratio)
    minus_y2 = -y * y
    dd_dbeta = 1.0 + ratio * (tau / (2.0 * alpha * T))
    # du1/dtau = -2 alpha s / tau^2, du2/dtau = -2 alpha (s - T) / tau^2.
    dd_dtau = ratio * (c / tau) - (2.0 * alpha * c / (tau * tau)) * (th1 * s - th2 * (s - T))
    dd_dT = -ratio * (c / T) + th2 * (2.0 * alpha * c / tau)
    dd_dalpha = -ratio * (c / alpha) + c * (th1 * v1 - th2 * v2)
    dd_dt_onset = (2.0 * alpha * c / tau) * (th2 - th1)
    partials = {
        "k_fin_ratio": minus_y2 * dd_dbeta * (-0.5 / (k_fin_ratio * k_fin_ratio)),
        "tau": minus_y2 * dd_dtau,
        "T": minus_y2 * dd_dT,
        "alpha": minus_y2 * dd_dalpha,
        "t_onset": minus_y2 * dd_dt_onset,
    }
    return y, partials


def long_tube(
    t: ArrayLike,
    k_fin_ratio: float,
    T: float,
    t_onset: float = 0.0,
) -> np.ndarray:
    """Long-tube limit (22), ``tau << T``: with ``s = t - t_onset``, ``1`` for ``s < 0``,
    ``1 / (1 + (1/k_fin_ratio - 1) s/T)`` for ``0 <= s < T``, and ``k_fin_ratio`` once the front
    has crossed the tube (``s >= T``). Continuous, with kinks at ``s = 0`` and ``s = T``.
    """
    require_positive(k_fin_ratio=k_fin_ratio, T=T)
    s = np.asarray(t, dtype=float) - t_onset
    fraction = np.clip(s / T, 0.0, 1.0)
    return 1.0 / (1.0 + (1.0 / k_fin_ratio - 1.0) * fraction)


def long_tube_jacobian(
    t: np.ndarray,
    k_fin_ratio: float,
    T: float,
    t_onset: float = 0.0,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Values of (22) and their partial derivatives (one-sided at the kinks, 0 outside 0<=s<T)."""
    require_positive(k_fin_ratio=k_fin_ratio, T=T)
    s = np.asarray(t, dtype=float) - t_onset
    b = 1.0 / k_fin_ratio - 1.0
    fraction = np.clip(s / T, 0.0, 1.0)
    y = 1.0 / (1.0 + b * fraction)
    y2 = y * y
    inside = ((s >= 0.0) & (s < T)).astype(float)
    partials = {
        "k_fin_ratio": y2 * fraction / (k_fin_ratio * k_fin_ratio),
        "T": y2 * b * fraction / T * inside,
        "t_onset": y2 * b / T * inside,
    }
    return y, partials
