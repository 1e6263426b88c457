"""Civan's porosity-permeability power law driven by a deposit history, and his diagnostic forms.

All are closed forms in the elapsed time ``s = x - t_onset`` (``x`` in seconds or pore volumes
injected; time-like parameters share its unit, rates carry its inverse). Before onset
(``s < 0``) the rock is unimpaired: K/K0 = 1.

- Power law, ``K/K0 = (phi/phi0)^n`` with ``phi/phi0 = 1 - theta(s)``, where ``theta`` is the
  fraction of the initial pore space filled by deposit. Chosen history: first order to a
  plateau, ``theta(s) = theta_inf (1 - exp(-s / t_dep))``. Its small-time limit is deposition
  at the constant rate ``theta_inf / t_dep`` (``theta ~ theta_inf s / t_dep``), and the final
  level is ``K_fin/K0 = (1 - theta_inf)^n``. ``n`` (about 3; 2.5-3.5 in the spec) and
  ``theta_inf`` trade off through that level, so ``n`` is fixed at 3 by default.
- Gradual pore blocking ``(K/K0)^(1/2) = 1 - C s``, single pore blocking ``K/K0 = 1 - C s``
  (both clipped at a floor once the pores are closed), cake filtration ``K0/K = 1 + C s``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from worker.models.arguments import require_positive

# K/K0 never goes below this (a closed core), so that relative (log) errors stay finite.
K_FLOOR = 1e-9


def civan_power_law(
    t: ArrayLike,
    theta_inf: float,
    t_dep: float,
    n: float = 3.0,
    t_onset: float = 0.0,
) -> np.ndarray:
    """``(1 - theta_inf (1 - exp(-s/t_dep)))^n`` for ``s = t - t_onset >= 0``, 1 before."""
    return civan_power_law_jacobian(t, theta_inf, t_dep, n, t_onset)[0]


def civan_power_law_jacobian(
    t: ArrayLike, theta_inf: float, t_dep: float, n: float = 3.0, t_onset: float = 0.0,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Values of the power law and their analytic partial derivatives."""
    require_positive(theta_inf=theta_inf, t_dep=t_dep, n=n)
    if not theta_inf < 1.0:
        raise ValueError(f"theta_inf must be < 1 (a fraction of the pore space), got {theta_inf}")
    s = np.asarray(t, dtype=float) - t_onset
    after = s > 0.0
    e = np.exp(-np.where(after, s, 0.0) / t_dep)
    g = 1.0 - e  # deposit fraction of its plateau
    ratio = 1.0 - theta_inf * g  # phi / phi0
    y = ratio**n
    dy_dratio = n * ratio ** (n - 1.0)
    partials = {
        "theta_inf": -dy_dratio * g,
        "t_dep": dy_dratio * theta_inf * e * np.where(after, s, 0.0) / (t_dep * t_dep),
        "n": y * np.log(ratio),
        "t_onset": dy_dratio * theta_inf * e / t_dep * after,
    }
    return y, partials


def _elapsed(t: ArrayLike, t_onset: float) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(t, dtype=float) - t_onset
    return np.maximum(s, 0.0), (s > 0.0).astype(float)


def gradual_pore_blocking(t: ArrayLike, rate: float, t_onset: float = 0.0) -> np.ndarray:
    """``K/K0 = max(1 - rate s, 0)^2`` (Civan: ``(K/K0)^(1/2) = 1 - C t``), floored."""
    return gradual_pore_blocking_jacobian(t, rate, t_onset)[0]


def gradual_pore_blocking_jacobian(t, rate, t_onset=0.0):
    require_positive(rate=rate)
    s, after = _elapsed(t, t_onset)
    root = 1.0 - rate * s
    open_ = root > np.sqrt(K_FLOOR)
    y = np.where(open_, root * root, K_FLOOR)
    d_root = np.where(open_, 2.0 * root, 0.0)
    return y, {"rate": -d_root * s, "t_onset": d_root * rate * after}


def single_pore_blocking(t: ArrayLike, rate: float, t_onset: float = 0.0) -> np.ndarray:
    """``K/K0 = max(1 - rate s, floor)`` (Civan: ``K/K0 = 1 - C t``)."""
    return single_pore_blocking_jacobian(t, rate, t_onset)[0]


def single_pore_blocking_jacobian(t, rate, t_onset=0.0):
    require_positive(rate=rate)
    s, after = _elapsed(t, t_onset)
    lin = 1.0 - rate * s
    open_ = lin > K_FLOOR
    y = np.where(open_, lin, K_FLOOR)
    return y, {"rate": np.where(open_, -s, 0.0), "t_onset": np.where(open_, rate * after, 0.0)}


def cake_filtration(t: ArrayLike, rate: float, t_onset: float = 0.0) -> np.ndarray:
    """``K/K0 = 1 / (1 + rate s)`` (Civan: ``K0/K = 1 + C t``)."""
    return cake_filtration_jacobian(t, rate, t_onset)[0]


def cake_filtration_jacobian(t, rate, t_onset=0.0):
    require_positive(rate=rate)
    s, after = _elapsed(t, t_onset)
    y = 1.0 / (1.0 + rate * s)
    y2 = y * y
    return y, {"rate": -y2 * s, "t_onset": y2 * rate * after}
