"""The deposition rule (spec section 2, "Deposition") and the optional re-entrainment rule.

A fluid particle becomes a deposit when all three hold (thresholds are parameters):

1. ``C > C_cr``;
2. its nearest wall or deposit particle is closer than the capture distance (default ``h``);
3. ``|v| < V_cr``.

Deposits are immobile (velocity zero), solids for the pressure condition, and interact with
the fluid through the pair viscosity ``(1 + k) mu / 2`` (``k = 10``), see :mod:`operators`.

Re-entrainment (switchable): a deposit whose kernel sum is at least ``release_exposure``
fluid (it sits on the deposit's surface) and whose surrounding fluid moves faster than
``V_release`` (default ``2 V_cr``) is released back into the flow with that fluid's mean
velocity (so it does not satisfy condition 3 again at once).

Every candidate is decided from the state before any conversion in the same call (a Jacobi
update), so the outcome does not depend on particle order or thread count.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID


@njit(cache=True, parallel=True)
def deposition_candidates(kind, vx, vy, C, dmin, C_cr, V_cr, capture, flag):
    """Flag fluid particles that satisfy the three conditions; returns nothing, fills ``flag``."""
    n = kind.size
    v2 = V_cr * V_cr
    for i in prange(n):
        flag[i] = (kind[i] == KIND_FLUID and C[i] > C_cr and dmin[i] < capture
                   and vx[i] * vx[i] + vy[i] * vy[i] < v2)


@njit(cache=True)
def release_candidates(kind, fluid_share, vbx, vby, exposure, V_release, flag):
    n = kind.size
    v2 = V_release * V_release
    for i in range(n):
        flag[i] = (kind[i] == KIND_DEPOSIT and fluid_share[i] >= exposure
                   and vbx[i] * vbx[i] + vby[i] * vby[i] > v2)


def deposition_rule_mask(kind: np.ndarray, vx: np.ndarray, vy: np.ndarray, C: np.ndarray,
                         dmin: np.ndarray, C_cr: float, V_cr: float,
                         capture: float) -> np.ndarray:
    """Boolean mask of the particles that deposit now (the three-condition rule)."""
    flag = np.zeros(kind.size, np.bool_)
    deposition_candidates(kind, vx, vy, C, dmin, C_cr, V_cr, capture, flag)
    return flag


def release_rule_mask(kind: np.ndarray, fluid_share: np.ndarray, vbx: np.ndarray,
                      vby: np.ndarray, exposure: float, V_release: float) -> np.ndarray:
    """Boolean mask of the deposits released now (the re-entrainment rule)."""
    flag = np.zeros(kind.size, np.bool_)
    release_candidates(kind, fluid_share, vbx, vby, exposure, V_release, flag)
    return flag
