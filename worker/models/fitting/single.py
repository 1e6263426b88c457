"""Fit one model to one K/K_init curve: :func:`fit_model`.

Checks the options (:mod:`.plan`), solves from several data-driven starts (:mod:`.solve`),
then reports estimates and intervals (:mod:`.uncertainty`) as a :class:`.result.FitResult`.
The rules the results follow are in the :mod:`worker.models.fitting` package docstring.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from worker.models.conditions import Conditions
from worker.models.fitting.plan import (
    FitPlan,
    bind_conditions,
    check_error_model,
    check_interval_method,
    check_loss,
    checked_conditions,
    resolve_model,
    validated_data,
)
from worker.models.fitting.result import FitResult, ParameterEstimate, information_criteria
from worker.models.fitting.solve import (
    Residuals,
    Solution,
    curve_values,
    parameter_scales,
    robust_scale,
    solve,
)
from worker.models.fitting.uncertainty import SolvedProblem, Uncertainty
from worker.models.registry import Model, propose_initial


def fit_model(
    model: Model | str,
    x: Any,
    y: Any,
    *,
    fixed: Mapping[str, float] | None = None,
    free: Iterable[str] | None = None,
    initial: Mapping[str, float] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    loss: str = "linear",
    x_unit: str = "s",
    curve_points: int = 400,
    weights: Any = None,
    f_scale: float | None = None,
    error_model: str = "absolute",
    conditions: Conditions | Mapping[str, float] | None = None,
    interval_method: str = "auto",
) -> FitResult:
    """Fit ``model`` to ``(x, y)`` by bounded least squares (``scipy.optimize.least_squares``, trf).

    Parameters in ``fixed`` are held at the given values; those in ``free`` are fitted even if the
    model fixes them by default (e.g. ``alpha``); the rest follow the model's defaults. ``initial``
    overrides the data-driven starting values of free parameters, ``bounds`` the model's bounds.
    ``x`` is in ``x_unit`` ("s" or "PV"), which time-like parameters carry. ``weights`` are
    per-point weights (``1/sigma_i^2``), all > 0. ``loss`` is one of ``LOSSES``; for a robust loss
    ``f_scale`` is the residual size beyond which points count as outliers, estimated from the
    point-to-point scatter of the data when not given.

    ``error_model`` "absolute" fits ``y - model`` (errors of constant size); "relative" fits
    ``ln y - ln model`` (errors proportional to y, as from noise on a measured pressure drop,
    since K/K0 = dP0/dP). Residuals and RMSE are reported as ``y - model`` either way; AIC
    and BIC are only comparable between fits with the same error model.

    ``conditions`` (a :class:`~worker.models.conditions.Conditions` or a dict of its fields) are
    the experiment's length, area, porosity, rate...; models that declare
    ``required_conditions`` need them (``ValueError`` naming the missing fields otherwise) and
    map ``x`` onto their internal pore-volume clock with them.

    ``interval_method`` ("auto", "wald" or "profile") chooses how the 95 % intervals are
    computed (package docstring); "profile" needs ``loss="linear"``.
    """
    model = resolve_model(model)
    check_interval_method(interval_method, loss)
    xs, ys, ws = validated_data(x, y, weights)
    check_error_model(error_model)
    relative = error_model == "relative"
    if relative and np.any(ys <= 0):
        raise ValueError(f"y must be > 0 for relative errors; first bad at index "
                         f"{int(np.flatnonzero(ys <= 0)[0])}")
    check_loss(loss)
    if not isinstance(x_unit, str) or not x_unit:
        raise ValueError(f"x_unit must be a non-empty string such as 's' or 'PV', got {x_unit!r}")
    if isinstance(curve_points, bool) or int(curve_points) != curve_points or curve_points < 2:
        raise ValueError(f"curve_points must be an integer >= 2, got {curve_points!r}")
    plan = FitPlan.build(model, fixed, free, initial, bounds,
                         n_points=xs.size).with_error_model(error_model)
    conditions = checked_conditions(model, conditions, x_unit)
    model = bind_conditions(model, conditions, x_unit)
    scale = robust_scale(loss, f_scale, xs, np.log(ys) if relative else ys, ws)

    with np.errstate(all="ignore"):
        starts = propose_initial(model, xs, ys, plan.bounds, conditions=conditions,
                                 x_unit=x_unit, fixed=plan.fixed_values)
    for start in starts:
        start.update(plan.fixed_values)
        start.update(plan.initial)
    if set(plan.initial) >= set(plan.free_names):
        starts = starts[:1]

    with np.errstate(all="ignore"):
        try:
            solution = solve(model, plan, xs, ys, ws, starts, loss, scale)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            return _failed_result(model, plan, xs, ys, starts[0], loss, x_unit, curve_points, exc)
        return _summarise(model, plan, xs, ys, ws, solution, loss, scale, x_unit, curve_points,
                          interval_method)


def _summarise(
    model: Model,
    plan: FitPlan,
    x: np.ndarray,
    y: np.ndarray,
    w: np.ndarray,
    solution: Solution,
    loss: str,
    f_scale: float,
    x_unit: str,
    curve_points: int,
    interval_method: str = "auto",
) -> FitResult:
    """Residuals, covariance, identifiability, intervals, information criteria and the curve."""
    problem = Residuals(model, plan, x, y, w)
    free_values = np.array([solution.values[name] for name in plan.free_names])
    x_span = float(np.ptp(x)) or 1.0
    scales = parameter_scales(model, plan.free_names, free_values, x_span)
    weighted = problem.fun(free_values)
    lower, upper = plan.bounds_arrays()
    solved = SolvedProblem(
        residuals=problem.fun, analytic_jacobian=problem.analytic_jac(), theta=free_values,
        lower=lower, upper=upper, scales=scales, weighted=weighted,
        jacobian=problem.jacobian_for_covariance(free_values, scales),
        active_mask=solution.active_mask, success=solution.success, basins=solution.basins)
    uncertainty = Uncertainty(solved, model, plan.free_names, loss=loss, f_scale=f_scale,
                              interval_method=interval_method, x_span=x_span, x_unit=x_unit)
    estimates = [
        uncertainty.estimate(plan.free_names.index(p.name)) if p.name in plan.free_names
        else ParameterEstimate.held(p, solution.values[p.name], x_unit)
        for p in model.parameters
    ]

    n, k = x.size, len(plan.free_names)
    aic, bic = information_criteria(float(np.sum(weighted**2)), n, k)
    residuals = y - curve_values(model, x, solution.values)
    curve_x = np.linspace(float(np.min(x)), float(np.max(x)), int(curve_points))
    return FitResult(
        model=model.name,
        x_unit=x_unit,
        loss=loss,
        parameters=estimates,
        correlation_names=list(plan.free_names),
        correlation=uncertainty.correlation(),
        residuals=residuals,
        rmse=float(np.sqrt(np.mean(residuals**2))),
        aic=aic,
        bic=bic,
        n_points=n,
        n_free=k,
        success=solution.success,
        status=solution.status,
        message=solution.message,
        nfev=solution.nfev,
        curve_x=curve_x,
        curve_y=curve_values(model, curve_x, solution.values),
        error_model="relative" if plan.relative_errors else "absolute",
    )


def _failed_result(
    model: Model,
    plan: FitPlan,
    x: np.ndarray,
    y: np.ndarray,
    start: dict[str, float],
    loss: str,
    x_unit: str,
    curve_points: int,
    error: Exception,
) -> FitResult:
    """What a fit that broke down reports: the starting values, no uncertainty, the reason."""
    estimates = [
        ParameterEstimate(
            p.name, start[p.name], None, None, None, p.name not in plan.free_names,
            False if p.name in plan.free_names else None, p.unit_for(x_unit),
        )
        for p in model.parameters
    ]
    k = len(plan.free_names)
    curve_x = np.linspace(float(np.min(x)), float(np.max(x)), int(curve_points))
    return FitResult(
        model=model.name, x_unit=x_unit, loss=loss, parameters=estimates,
        correlation_names=list(plan.free_names), correlation=np.full((k, k), np.nan),
        residuals=np.full(x.size, np.nan), rmse=math.nan, aic=math.nan, bic=math.nan,
        n_points=x.size, n_free=k, success=False, status=None,
        message=f"fit failed: {type(error).__name__}: {error}", nfev=0,
        curve_x=curve_x, curve_y=curve_values(model, curve_x, start),
    )
