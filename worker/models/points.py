"""Which measured points a model can use: finite time and K/K0, and K/K0 > 0."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def usable_mask(x: ArrayLike, y: ArrayLike) -> np.ndarray:
    """True where ``x`` and ``y`` are finite and ``y > 0`` (a K/K0 a model can be fitted to)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return np.isfinite(x) & np.isfinite(y) & (y > 0)


def usable_points(x: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` restricted to :func:`usable_mask`."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    keep = usable_mask(x, y)
    return x[keep], y[keep]


def fixed_subset(n: int, limit: int, seed: int) -> np.ndarray:
    """Indices of at most ``limit`` of ``n`` points: a fixed random subset (sorted, the same for
    the same ``seed``) when ``n`` exceeds ``limit``, every index otherwise (``limit`` 0: all)."""
    if limit == 0 or n <= limit:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, size=limit, replace=False))
