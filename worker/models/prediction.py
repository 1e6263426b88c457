"""A slim tube predicted from a pore-scale run: (21) with the run's single-cell fit (15).

The cell fit gives K_fin/K_init, tau and alpha; the tube adds T, the spread of onset times
along it. T is either the experiment's time at one pore volume injected, or fitted to the
measured K/K0 with everything else held: a one-parameter solve, quick enough for a request.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from worker.models.fitting import fit_model
from worker.models.points import usable_points
from worker.models.slim_tube import slim_tube

#: Fewest usable measured points a prediction is compared with.
MIN_POINTS = 3


@dataclass(frozen=True)
class CellFit:
    """What (21) takes from a single-cell fit of (15): K_fin/K_init, tau (s) and alpha."""

    k_fin_ratio: float
    tau: float
    alpha: float = 3.0


@dataclass(frozen=True)
class TubePrediction:
    """(21) beside the measured curve on the usable measured points (time in s)."""

    time: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    T: float
    T_ci95: tuple[float | None, float | None] | None
    rmse: float


class PredictionError(ValueError):
    """A prediction that cannot be made; ``reason`` says which input is lacking."""

    def __init__(self, reason: Literal["too_few_points", "no_T", "T_not_fitted"], message: str) -> None:
        super().__init__(message)
        self.reason = reason


def predict_slim_tube(
    t: ArrayLike,
    k_over_k0: ArrayLike,
    cell: CellFit,
    *,
    T: float | None = None,
    fit_T: bool = False,
) -> TubePrediction:
    """(21) with ``cell``'s K_fin/K_init, tau and alpha (onset at 0), compared with the measured
    ``(t, K/K0)`` on its usable points (:func:`worker.models.points.usable_mask`).

    ``T`` (s) is used as given unless ``fit_T``; then it is fitted alone: ``fit_model`` of
    ``slim_tube`` with ``k_fin_ratio``, ``tau``, ``alpha`` and ``t_onset`` fixed and relative
    errors (a one-parameter least-squares solve), its 95 % interval reported. ``rmse`` is of
    ``predicted - measured``. Raises :class:`PredictionError` with fewer than
    :data:`MIN_POINTS` usable points, without a positive ``T`` when not fitting, or when the
    fit of ``T`` fails.
    """
    t, y = usable_points(t, k_over_k0)
    if t.size < MIN_POINTS:
        raise PredictionError("too_few_points", f"fewer than {MIN_POINTS} usable K/K0 points")
    ci = None
    if fit_T:
        fit = fit_model("slim_tube", t, y, fixed={"k_fin_ratio": cell.k_fin_ratio, "tau": cell.tau,
                                                  "alpha": cell.alpha, "t_onset": 0.0},
                        error_model="relative")
        if not fit.success:
            raise PredictionError("T_not_fitted", fit.message)
        estimate = next(p for p in fit.parameters if p.name == "T")
        T, ci = _finite(estimate.value), (_finite(estimate.ci95_low), _finite(estimate.ci95_high))
    elif not T:
        raise PredictionError("no_T", "no T given and none to fit")
    if T is None:
        raise PredictionError("T_not_fitted", "the fitted T is not finite")
    curve = slim_tube(t, cell.k_fin_ratio, cell.tau, T, cell.alpha)
    rmse = float(np.sqrt(np.mean((curve - y) ** 2)))
    return TubePrediction(time=t, measured=y, predicted=curve, T=float(T), T_ci95=ci, rmse=rmse)


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)
