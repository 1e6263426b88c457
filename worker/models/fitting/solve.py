"""The solve: weighted residuals of a model against data, and the multistart least squares.

Residuals are ``sqrt(w) (model - y)`` (or ``sqrt(w) (ln model - ln y)`` for relative errors)
over the free parameters of a :class:`~worker.models.fitting.plan.FitPlan`. :func:`solve`
screens several starting points, on a subsample when the data are long, and polishes the best
on all the data with ``scipy.optimize.least_squares`` (trf, bounded, robust loss if asked).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from worker.models.fitting.plan import FitPlan, number
from worker.models.registry import Model, Parameter

_TINY = 1e-300  # floor on model values before taking logs (relative errors)

# Multistart screening runs on at most this many evenly spaced points; the best start is then
# polished on all the data. Keeps a 10,000-point fit fast without losing the global search.
_SCREEN_POINTS = 1000


@dataclass
class Solution:
    """Where the least squares ended: all parameter values and scipy's report."""

    values: dict[str, float]
    active_mask: np.ndarray
    success: bool
    status: int
    message: str
    nfev: int
    # Distinct end points of the screened starts (free values, best first): the basins the
    # multistart found, which seed the profile's conditional fits.
    basins: list[np.ndarray] = field(default_factory=list)


class Residuals:
    """Weighted residuals ``sqrt(w) (model - y)`` and their Jacobian over the free parameters.

    Values and partial derivatives come from one model evaluation, cached for the ``jac`` call
    that ``least_squares`` makes at the same point right after ``fun``.
    """

    def __init__(self, model: Model, plan: FitPlan, x: np.ndarray, y: np.ndarray, w: np.ndarray):
        self.model, self.plan, self.x, self.y = model, plan, x, y
        self.sqrt_w = np.sqrt(w)
        self._log_y = np.log(y) if plan.relative_errors else y
        self._predicted = y
        self._key: bytes | None = None
        self._partials: dict[str, np.ndarray] = {}

    def parameters(self, free_values: np.ndarray) -> dict[str, float]:
        """All parameter values: the plan's fixed ones and ``free_values`` for the free ones."""
        values = dict(self.plan.fixed_values)
        values.update(zip(self.plan.free_names, map(float, free_values)))
        return values

    def fun(self, free_values: np.ndarray) -> np.ndarray:
        """The weighted residual vector at ``free_values``."""
        params = self.parameters(free_values)
        if self.model.jacobian is None:
            predicted = self.model.function(self.x, **params)
        else:
            predicted, self._partials = self.model.jacobian(self.x, **params)
            self._key = free_values.tobytes()
        if self.plan.relative_errors:
            self._predicted = np.maximum(predicted, _TINY)
            return self.sqrt_w * (np.log(self._predicted) - self._log_y)
        return self.sqrt_w * (predicted - self.y)

    def jac(self, free_values: np.ndarray) -> np.ndarray:
        """Analytic Jacobian of :meth:`fun` (models with a ``jacobian`` only)."""
        if self._key != free_values.tobytes():
            self.fun(free_values)
        columns = np.column_stack([self._partials[name] for name in self.plan.free_names])
        if self.plan.relative_errors:  # d ln f / dp = (df/dp) / f
            columns = columns / self._predicted[:, None]
        return columns * self.sqrt_w[:, None]

    def jacobian_for_covariance(self, free_values: np.ndarray, scales: np.ndarray) -> np.ndarray:
        """Analytic Jacobian, or central differences (one-sided at a bound) for models without."""
        if self.model.jacobian is not None:
            return self.jac(free_values)
        lower, upper = self.bounds_arrays()
        columns = []
        for i, step in enumerate(1e-6 * scales):
            up, down = free_values.copy(), free_values.copy()
            up[i] = min(free_values[i] + step, upper[i])
            down[i] = max(free_values[i] - step, lower[i])
            columns.append((self.fun(up) - self.fun(down)) / (up[i] - down[i]))
        return np.column_stack(columns)

    def bounds_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) arrays over the free parameters."""
        return self.plan.bounds_arrays()

    def analytic_jac(self) -> Any:
        """:meth:`jac` when the model has an analytic Jacobian, else ``None``."""
        return self.jac if self.model.jacobian is not None else None

    def least_squares_jac(self) -> Any:
        """The ``jac`` argument for ``least_squares``: analytic, or "2-point" differences."""
        return self.analytic_jac() or "2-point"


def solve(
    model: Model,
    plan: FitPlan,
    x: np.ndarray,
    y: np.ndarray,
    w: np.ndarray,
    starts: list[dict[str, float]],
    loss: str,
    f_scale: float,
) -> Solution:
    """Screen the starts (on a subsample when the data are long), polish the best on all data."""
    x_span = float(np.ptp(x)) or 1.0
    p_count = len(plan.free_names)

    def run(problem: Residuals, start: dict[str, float], max_nfev: int | None):
        lower, upper = problem.bounds_arrays()
        x0 = np.array([start[name] for name in plan.free_names], dtype=float)
        return least_squares(
            problem.fun, x0, jac=problem.least_squares_jac(), bounds=(lower, upper),
            method="trf", loss=loss, f_scale=f_scale,
            x_scale=parameter_scales(model, plan.free_names, x0, x_span), max_nfev=max_nfev,
        )

    full = Residuals(model, plan, x, y, w)
    ends: list[tuple[float, np.ndarray]] = []
    if len(starts) == 1:
        best_start = starts[0]
    else:
        if x.size > 2 * _SCREEN_POINTS:
            keep = np.linspace(0, x.size - 1, _SCREEN_POINTS).round().astype(int)
            screen = Residuals(model, plan, x[keep], y[keep], w[keep])
        else:
            screen = full
        best_cost, best_start = math.inf, starts[0]
        for start in starts:
            try:
                trial = run(screen, start, max_nfev=40 * p_count)
            except (ValueError, ArithmeticError, np.linalg.LinAlgError):
                continue
            if np.isfinite(trial.cost):
                ends.append((float(trial.cost), trial.x))
                if trial.cost < best_cost:
                    best_cost, best_start = trial.cost, full.parameters(trial.x)
    result = run(full, best_start, max_nfev=None)
    return Solution(
        values=full.parameters(result.x),
        active_mask=np.asarray(result.active_mask),
        success=bool(result.success) and bool(np.isfinite(result.cost)),
        status=int(result.status),
        message=str(result.message),
        nfev=int(result.nfev),
        basins=_distinct(ends),
    )


def _distinct(ends: list[tuple[float, np.ndarray]], rtol: float = 1e-2) -> list[np.ndarray]:
    """Screened end points, best first, without near-duplicates (all parameters within rtol)."""
    kept: list[np.ndarray] = []
    for _, point in sorted(ends, key=lambda pair: pair[0]):
        if not any(np.all(np.abs(point - other) <= rtol * np.maximum(np.abs(other), 1e-300))
                   for other in kept):
            kept.append(point)
    return kept


def parameter_scale(parameter: Parameter, value: float, x_span: float) -> float:
    """Typical size of a free parameter, so that the trust region treats all parameters alike.

    ``|value|`` for a parameter bounded below by 0 (unless 0), else a tenth of the x span.
    """
    return abs(value) if parameter.lower >= 0.0 and value != 0.0 else 0.1 * x_span


def parameter_scales(model: Model, names: Sequence[str], values: Sequence[float] | np.ndarray,
                     x_span: float) -> np.ndarray:
    """:func:`parameter_scale` of each named parameter of ``model`` at its value."""
    return np.array([parameter_scale(model.parameter(name), value, x_span)
                     for name, value in zip(names, values)])


def robust_scale(loss: str, given: float | None, x: np.ndarray, y: np.ndarray,
                 w: np.ndarray) -> float:
    """Soft threshold between inliers and outliers for robust losses, in weighted-residual units.

    ``given`` when set (checked finite and > 0); 1 for the linear loss; otherwise the noise
    level from the median absolute difference of neighbouring points (``1.4826 MAD / sqrt 2``),
    robust to the outliers themselves and to the curve's slope.
    """
    if given is not None:
        value = number(given, "f_scale")
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"f_scale must be finite and > 0, got {given!r}")
        return value
    if loss == "linear":
        return 1.0
    order = np.argsort(x, kind="stable")
    weighted_y = (np.sqrt(w) * y)[order]
    if weighted_y.size >= 3:
        noise = 1.4826 * float(np.median(np.abs(np.diff(weighted_y)))) / math.sqrt(2.0)
    else:
        noise = 0.0
    if not (math.isfinite(noise) and noise > 0.0):
        noise = 1e-3 * (float(np.ptp(weighted_y)) or 1.0)
    return noise


def robust_weights(loss: str, z: np.ndarray) -> np.ndarray:
    """IRLS weights ``rho'(z)`` of scipy's losses, ``z = (r / f_scale)^2``."""
    if loss == "linear":
        return np.ones_like(z)
    if loss == "soft_l1":
        return 1.0 / np.sqrt(1.0 + z)
    if loss == "huber":
        return np.where(z <= 1.0, 1.0, 1.0 / np.sqrt(np.maximum(z, 1.0)))
    if loss == "cauchy":
        return 1.0 / (1.0 + z)
    return 1.0 / (1.0 + z * z)  # arctan


def curve_values(model: Model, x: np.ndarray, values: Mapping[str, float]) -> np.ndarray:
    """``model`` at ``x`` with all parameter ``values``; NaN where it cannot be evaluated."""
    try:
        return np.asarray(model.function(x, **values), dtype=float)
    except (ValueError, ArithmeticError):
        return np.full(x.size, np.nan)
