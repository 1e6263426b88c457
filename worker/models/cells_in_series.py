"""Cells in series, (14) and (16): the harmonic mean of shifted single-cell curves, summed directly.

Used to check the closed form (21) and for tubes too short for it. The independent variable is
unit-agnostic (seconds or pore volumes injected); ``tau`` and ``T`` share its unit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from worker.models.arguments import require_positive

# Elements of the (times x cells) block evaluated at once: about 8 MB of float64 per temporary.
_BLOCK_ELEMENTS = 1_000_000


def cells_in_series(
    t: ArrayLike,
    k_fin_ratio: float,
    tau: float,
    T: float,
    n_cells: int,
    alpha: float = 3.0,
    t_onset: float = 0.0,
) -> np.ndarray:
    """Kbar/K_init of ``n_cells`` equal cells in series, (16)::

        1 / Kbar = (1/n) sum_{i=0}^{n-1} 1 / f_0(t - t_onset - i dt),   dt = T / n

    Cell ``i`` starts declining at ``t_onset + i T/n`` (cell 0 at the inlet at ``t_onset``), the
    convention of the project's 20,000-cell reference. As ``n -> inf`` this tends to (21); for
    finite ``n`` it lags the closed form by about half a cell (``dt/2``).
    Memory stays bounded for any ``n`` and ``len(t)``: the sum runs over blocks of cells.
    """
    require_positive(k_fin_ratio=k_fin_ratio, tau=tau, T=T)
    if int(n_cells) != n_cells or n_cells < 1:
        raise ValueError(f"n_cells must be an integer >= 1, got {n_cells!r}")
    n_cells = int(n_cells)
    t = np.asarray(t, dtype=float)
    flat = t.reshape(-1)
    half_b = 0.5 * (1.0 / k_fin_ratio - 1.0)
    dt_cell = T / n_cells
    cells_per_block = max(1, _BLOCK_ELEMENTS // max(1, flat.size))
    inverse_sum = np.zeros(flat.size)
    for start in range(0, n_cells, cells_per_block):
        onsets = t_onset + dt_cell * np.arange(start, min(start + cells_per_block, n_cells))
        u = alpha * (2.0 * (flat[:, None] - onsets[None, :]) / tau - 1.0)
        # 1/f_i = 1 + (b/2)(1 + tanh(u_i)): no division needed inside the sum.
        inverse_sum += (1.0 + half_b * (1.0 + np.tanh(u))).sum(axis=1)
    return (n_cells / inverse_sum).reshape(t.shape)
