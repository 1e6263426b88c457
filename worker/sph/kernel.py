"""Quintic Wendland (C2) kernel in 2-D with compact support radius ``h`` (spec section 2).

    W(r, h) = 7 / (pi h^2) (1 - q)^4 (1 + 4 q),   q = r / h < 1

The solver only needs ``W`` and ``F = (dW/dr) / r = -140 / (pi h^4) (1 - q)^3``, so that
``grad_i W(r_ij) = F r_ij`` without dividing by ``r`` (finite at ``r = 0``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# LLVM fast-math flags of the neighbour-loop kernels: fused multiply-add and reciprocal
# multiplication instead of division (~30 % faster). No "nnan"/"ninf" (the loops rely on inf
# and on NaN comparisons) and no "reassoc" (sums keep their order). Results differ from
# strict IEEE evaluation in the last bits, identically for every thread count and restart.
FAST = {"contract", "arcp"}

KIND_FLUID = 0
KIND_WALL = 1
KIND_DEPOSIT = 2


@njit(cache=True, inline="always")
def wendland_w(r: float, h: float) -> float:
    q = r / h
    if q >= 1.0:
        return 0.0
    a = 1.0 - q
    a2 = a * a
    return 7.0 / (math.pi * h * h) * a2 * a2 * (1.0 + 4.0 * q)


@njit(cache=True, inline="always")
def wendland_f(r: float, h: float) -> float:
    """(dW/dr)/r, negative inside the support."""
    q = r / h
    if q >= 1.0:
        return 0.0
    a = 1.0 - q
    h2 = h * h
    return -140.0 / (math.pi * h2 * h2) * a * a * a


def kernel_values(r: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised ``(W, F)`` for tests and plots (NumPy, not jitted)."""
    r = np.asarray(r, dtype=float)
    q = r / h
    a = np.clip(1.0 - q, 0.0, None)
    w = 7.0 / (np.pi * h * h) * a**4 * (1.0 + 4.0 * q)
    f = -140.0 / (np.pi * h**4) * a**3
    return w, f
