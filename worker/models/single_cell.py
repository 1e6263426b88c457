"""Single-cell permeability decline, the paper's (15) as repaired in ``spec/physics.md`` section 3.

The independent variable is unit-agnostic: seconds, or pore volumes injected (PV). ``tau`` and
``t_onset`` are in the same unit as ``t``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from worker.models.arguments import require_positive


def single_cell(
    t: ArrayLike,
    k_fin_ratio: float,
    tau: float,
    alpha: float = 3.0,
    t_onset: float = 0.0,
) -> np.ndarray:
    """K/K_init of one cell: ``1 / (1 + (b/2)(1 + tanh(alpha (2 (t - t_onset)/tau - 1))))``.

    ``b = 1/k_fin_ratio - 1`` (= K_init/K_fin - 1), so the curve runs from about 1 before onset to
    ``k_fin_ratio`` as ``t -> inf``; half the decline happens at ``t_onset + tau/2``. ``alpha``
    sets the steepness (paper: 3). Vectorised over ``t``.
    """
    require_positive(k_fin_ratio=k_fin_ratio, tau=tau)
    t = np.asarray(t, dtype=float)
    b = 1.0 / k_fin_ratio - 1.0
    u = alpha * (2.0 * (t - t_onset) / tau - 1.0)
    return 1.0 / (1.0 + 0.5 * b * (1.0 + np.tanh(u)))


def single_cell_jacobian(
    t: np.ndarray,
    k_fin_ratio: float,
    tau: float,
    alpha: float = 3.0,
    t_onset: float = 0.0,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Values of (15) and their analytic partial derivatives with respect to every parameter."""
    require_positive(k_fin_ratio=k_fin_ratio, tau=tau)
    t = np.asarray(t, dtype=float)
    b = 1.0 / k_fin_ratio - 1.0
    s = t - t_onset
    u = alpha * (2.0 * s / tau - 1.0)
    th = np.tanh(u)
    f = 1.0 / (1.0 + 0.5 * b * (1.0 + th))
    f2 = f * f
    # dD/du with D = 1/f; dD/db = (1 + tanh)/2, db/dk = -1/k^2.
    dd_du = 0.5 * b * (1.0 - th * th)
    partials = {
        "k_fin_ratio": f2 * 0.5 * (1.0 + th) / (k_fin_ratio * k_fin_ratio),
        "tau": f2 * dd_du * (2.0 * alpha * s / (tau * tau)),
        "alpha": -f2 * dd_du * (2.0 * s / tau - 1.0),
        "t_onset": f2 * dd_du * (2.0 * alpha / tau),
    }
    return f, partials
