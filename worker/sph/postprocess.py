"""Post-processing: fit the single-cell model (15) to a run's K(t)/K_init.

Uses ``worker.models.fit_model("single_cell", t, y)`` (the repaired (15) of spec section 3):
free ``k_fin_ratio`` (K_fin/K_init), ``tau`` and ``t_onset``, ``alpha`` fixed at 3.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from worker.sph.snapshots import read_series


def fit_single_cell(t: np.ndarray, k_ratio: np.ndarray, **kwargs: Any) -> dict[str, Any]:
    """Fit (15) to ``(t, K/K_init)`` for ``t >= 0``; returns the fit's ``to_dict()``.

    The onset time is fitted too (``free=["t_onset"]``) unless the caller says otherwise:
    deposition starts when the front reaches the grains, not at injection.
    """
    from worker.models import fit_model

    t = np.asarray(t, dtype=float)
    y = np.asarray(k_ratio, dtype=float)
    keep = (t >= 0) & np.isfinite(y)
    if keep.sum() < 5:
        raise ValueError("need at least 5 samples with t >= 0 and finite K/K_init")
    kwargs.setdefault("free", ["t_onset"])
    return fit_model("single_cell", t[keep], y[keep], **kwargs).to_dict()


def fit_run(out_dir: str | Path, **kwargs: Any) -> dict[str, Any]:
    """Fit (15) to the ``series.npz`` of a finished run folder."""
    s = read_series(Path(out_dir))
    return fit_single_cell(s["t"], s["K_ratio"], **kwargs)
