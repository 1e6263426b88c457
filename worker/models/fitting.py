"""Least-squares fits of registered models to K/K_init data, with honest uncertainty.

Rules the results follow (they are what the API and reports show):

- Covariance: ``s^2 (J^T W J)^-1`` from the Jacobian at the solution, by SVD of the column-scaled
  Jacobian; ``s^2 = sum(W r^2) / (n - p)``. ``W`` holds the user weights and, for a robust loss,
  the iteratively-reweighted-least-squares weights ``rho'((r/f_scale)^2)``, so outliers that the
  loss discounts do not inflate the error bars.
- 95 % confidence intervals, by ``interval_method``: "wald" ``value +- t(0.975, n - p) * stderr``
  (Student t, n - p dof); "profile" the profile-likelihood interval of
  :mod:`worker.models.profile` (``S(c) - S0 <= t(0.975, n - p)^2 s^2``), which may be open on a
  side the data do not bound (that bound ``None``, ``ci95_*_bounded`` False); "auto" (default)
  profiles every free parameter of a model registered with ``interval_method="profile"`` (the
  PDE models) and any parameter the Wald rules below flag practically not identifiable (finite
  but too large a standard error, or on a bound), and uses Wald intervals for the rest.
  Profiles need ``loss="linear"``; with a robust loss "auto" means Wald.
- A free parameter is *not identifiable* (``identifiable=False``, CI ``None``) when any holds:
  its Jacobian column is zero; it loads on a direction whose singular value is below
  ``1e-10`` of the largest (the data cannot tell it from the others); its standard error exceeds
  its scale (``|value|`` for parameters bounded below by 0, the x span of the data for location
  parameters such as ``t_onset``); or it sits on a bound. Its standard error is still reported
  when finite. A profiled parameter is identifiable when its profile interval is bounded on
  both sides (practical identifiability); a structurally non-identifiable one (zero column or
  null direction) is never profiled and gets no interval.
- Information criteria, Gaussian likelihood with ``k`` = number of free parameters and
  ``SSR`` the weighted sum of squared residuals: ``AIC = n ln(SSR/n) + 2k``,
  ``BIC = n ln(SSR/n) + k ln n``. Comparable between models fitted to the same data and weights.
- Residuals are ``y - model``, unweighted; ``rmse`` is their root mean square.

``fit_model`` raises ``ValueError`` for invalid input only; numerical trouble on valid input gives
a :class:`FitResult` with ``success=False`` and the reason in ``message``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.special import stdtrit

from worker.models.conditions import Conditions
from worker.models.profile import ProfileError, ProfileInterval, profile_interval
from worker.models.registry import Model, Parameter, get_model, missing_conditions, propose_initial

LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
INTERVAL_METHODS = ("auto", "wald", "profile")
ERROR_MODELS = ("absolute", "relative")
_TINY = 1e-300  # floor on model values before taking logs (relative errors)

# Multistart screening runs on at most this many evenly spaced points; the best start is then
# polished on all the data. Keeps a 10,000-point fit fast without losing the global search.
_SCREEN_POINTS = 1000
_RANK_RCOND = 1e-10
_NULL_LOADING = 1e-3


@dataclass(frozen=True)
class ParameterEstimate:
    """A fitted (or fixed) parameter; ``stderr`` and CI are ``None`` where not meaningful."""

    name: str
    value: float
    stderr: float | None
    ci95_low: float | None
    ci95_high: float | None
    fixed: bool
    identifiable: bool | None
    unit: str
    # "wald" or "profile" when an interval is reported, None otherwise (fixed, or no interval).
    interval_method: str | None = None
    # Whether the data bound each side; False: the interval is open there (ci95 bound None,
    # it runs to the parameter's bound). None when no interval is reported.
    ci95_low_bounded: bool | None = None
    ci95_high_bounded: bool | None = None


@dataclass
class FitResult:
    """Everything a fit reports. ``to_dict()`` is JSON-safe (no NaN or inf, plain types)."""

    model: str
    x_unit: str
    loss: str
    parameters: list[ParameterEstimate]
    correlation_names: list[str]
    correlation: np.ndarray
    residuals: np.ndarray
    rmse: float
    aic: float
    bic: float
    n_points: int
    n_free: int
    success: bool
    status: int | None
    message: str
    nfev: int
    curve_x: np.ndarray
    curve_y: np.ndarray
    error_model: str = "absolute"

    @property
    def values(self) -> dict[str, float]:
        """All parameter values by name, fixed ones included (ready for ``model.function``)."""
        return {p.name: p.value for p in self.parameters}

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "x_unit": self.x_unit,
            "loss": self.loss,
            "error_model": self.error_model,
            "parameters": [
                {
                    "name": p.name,
                    "value": _json_float(p.value),
                    "stderr": _json_float(p.stderr),
                    "ci95_low": _json_float(p.ci95_low),
                    "ci95_high": _json_float(p.ci95_high),
                    "fixed": p.fixed,
                    "identifiable": p.identifiable,
                    "unit": p.unit,
                    "interval_method": p.interval_method,
                    "ci95_low_bounded": p.ci95_low_bounded,
                    "ci95_high_bounded": p.ci95_high_bounded,
                }
                for p in self.parameters
            ],
            "correlation": {
                "names": list(self.correlation_names),
                "matrix": _json_array(self.correlation),
            },
            "residuals": _json_array(self.residuals),
            "rmse": _json_float(self.rmse),
            "aic": _json_float(self.aic),
            "bic": _json_float(self.bic),
            "n_points": int(self.n_points),
            "n_free": int(self.n_free),
            "success": bool(self.success),
            "status": None if self.status is None else int(self.status),
            "message": str(self.message),
            "nfev": int(self.nfev),
            "curve": {"x": _json_array(self.curve_x), "y": _json_array(self.curve_y)},
        }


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
    computed (module docstring); "profile" needs ``loss="linear"``.
    """
    model = _resolve_model(model)
    if interval_method not in INTERVAL_METHODS:
        raise ValueError(f"interval_method must be one of {list(INTERVAL_METHODS)}, "
                         f"got {interval_method!r}")
    if interval_method == "profile" and loss != "linear":
        raise ValueError("interval_method 'profile' needs loss='linear' (the profile follows "
                         "the sum of squares)")
    xs, ys, ws = _validated_data(x, y, weights)
    if error_model not in ERROR_MODELS:
        raise ValueError(f"error_model must be one of {list(ERROR_MODELS)}, got {error_model!r}")
    relative = error_model == "relative"
    if relative and np.any(ys <= 0):
        raise ValueError(f"y must be > 0 for relative errors; first bad at index "
                         f"{int(np.flatnonzero(ys <= 0)[0])}")
    if loss not in LOSSES:
        raise ValueError(f"loss must be one of {list(LOSSES)}, got {loss!r}")
    if not isinstance(x_unit, str) or not x_unit:
        raise ValueError(f"x_unit must be a non-empty string such as 's' or 'PV', got {x_unit!r}")
    if isinstance(curve_points, bool) or int(curve_points) != curve_points or curve_points < 2:
        raise ValueError(f"curve_points must be an integer >= 2, got {curve_points!r}")
    plan = replace(_FitPlan.build(model, fixed, free, initial, bounds, n_points=xs.size),
                   relative_errors=relative)
    conditions = _checked_conditions(model, conditions, x_unit)
    model = bind_conditions(model, conditions, x_unit)
    scale = _f_scale(loss, f_scale, xs, np.log(ys) if relative else ys, ws)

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
            solution = _solve(model, plan, xs, ys, ws, starts, loss, scale)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            return _failed_result(model, plan, xs, ys, starts[0], loss, x_unit, curve_points, exc)
        return _summarise(model, plan, xs, ys, ws, solution, loss, scale, x_unit, curve_points,
                          interval_method)


@dataclass(frozen=True)
class _FitPlan:
    """Which parameters are free, their bounds, the fixed values and user starting values."""

    free_names: tuple[str, ...]
    fixed_values: dict[str, float]
    initial: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    relative_errors: bool = False

    @classmethod
    def build(
        cls,
        model: Model,
        fixed: Mapping[str, float] | None,
        free: Iterable[str] | None,
        initial: Mapping[str, float] | None,
        bounds: Mapping[str, tuple[float, float]] | None,
        n_points: int,
    ) -> _FitPlan:
        names = model.parameter_names
        fixed = dict(fixed or {})
        free_set = set([free] if isinstance(free, str) else (free or ()))
        initial = dict(initial or {})
        user_bounds = dict(bounds or {})
        for field_name, given in (("fixed", fixed), ("free", free_set), ("initial", initial),
                                  ("bounds", user_bounds)):
            for name in given:
                if name not in names:
                    raise ValueError(
                        f"{field_name}: unknown parameter {name!r} for model {model.name}; "
                        f"its parameters are {list(names)}"
                    )
        both = free_set & set(fixed)
        if both:
            raise ValueError(f"parameter {sorted(both)[0]!r} is both in fixed and in free")

        effective_bounds = {}
        for p in model.parameters:
            pair = user_bounds.get(p.name, (p.lower, p.upper))
            if isinstance(pair, (str, bytes)) or np.size(pair) != 2:
                raise ValueError(f"bounds for parameter {p.name!r} must be a (lower, upper) pair")
            lower = _number(pair[0], f"bounds for parameter {p.name!r}: lower")
            upper = _number(pair[1], f"bounds for parameter {p.name!r}: upper")
            if not lower < upper:
                raise ValueError(
                    f"bounds for parameter {p.name!r}: lower {lower} must be < upper {upper}")
            effective_bounds[p.name] = (lower, upper)

        free_names = tuple(
            p.name for p in model.parameters
            if p.name in free_set or (p.name not in fixed and p.name not in model.fixed_by_default)
        )
        fixed_values = {}
        for p in model.parameters:
            if p.name in free_names:
                if p.integer:
                    raise ValueError(f"parameter {p.name!r} is an integer setting of model "
                                     f"{model.name}: it can be fixed, not fitted")
                continue
            value = _number(fixed.get(p.name, p.default), f"fixed value of parameter {p.name!r}")
            if p.integer and value != int(value):
                raise ValueError(f"fixed value of parameter {p.name!r} must be an integer")
            if not math.isfinite(value):
                raise ValueError(f"fixed value of parameter {p.name!r} must be finite, got {value}")
            _require_within(p.name, "fixed value", value, effective_bounds[p.name])
            fixed_values[p.name] = value
        if not free_names:
            raise ValueError(f"all parameters of model {model.name} are fixed: nothing to fit")
        for name, value in initial.items():
            if name not in free_names:
                raise ValueError(
                    f"initial value given for parameter {name!r}, which is fixed; "
                    f"use fixed={{{name!r}: ...}} or free=[{name!r}]"
                )
            value = _number(value, f"initial value of parameter {name!r}")
            if not math.isfinite(value):
                raise ValueError(f"initial value of parameter {name!r} must be finite")
            _require_within(name, "initial value", value, effective_bounds[name])
            initial[name] = value
        if n_points < len(free_names) + 1:
            raise ValueError(
                f"x, y: {n_points} points is too few for {len(free_names)} free parameters "
                f"({list(free_names)}); need at least {len(free_names) + 1}"
            )
        return cls(free_names, fixed_values, initial, effective_bounds)


def check_fit_options(
    model: Model | str,
    *,
    fixed: Mapping[str, float] | None = None,
    free: Iterable[str] | None = None,
    initial: Mapping[str, float] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    loss: str = "linear",
    conditions: Conditions | Mapping[str, float] | None = None,
    x_unit: str | None = None,
) -> None:
    """Raise the ``ValueError`` that ``fit_model`` would raise for these options, without data.

    Lets a service reject bad options when they are submitted rather than in a worker. When
    ``conditions`` are given (an experiment's), a model that needs conditions they lack is
    rejected, naming them (``x_unit`` "PV" relaxes the fields only needed for x in seconds).
    """
    if loss not in LOSSES:
        raise ValueError(f"loss must be one of {list(LOSSES)}, got {loss!r}")
    model = _resolve_model(model)
    _FitPlan.build(model, fixed, free, initial, bounds, n_points=sys.maxsize)
    if conditions is not None:
        _checked_conditions(model, conditions, x_unit)


def _checked_conditions(model: Model, conditions: Any, x_unit: str | None) -> Conditions | None:
    """Conditions as a dataclass; ``ValueError`` naming what a conditions model lacks."""
    if conditions is not None and not isinstance(conditions, Conditions):
        if not isinstance(conditions, Mapping):
            raise ValueError("conditions must be a Conditions or a mapping of its fields")
        conditions = Conditions.from_mapping(dict(conditions))
    if model.uses_conditions:
        lacking = missing_conditions(model, conditions, x_unit)
        if lacking:
            raise ValueError(f"conditions: model {model.name} needs {lacking}, which the "
                             f"experiment lacks")
        if x_unit is not None and x_unit not in ("s", "PV"):
            raise ValueError(f"x_unit must be 's' or 'PV' for model {model.name}, got {x_unit!r}")
    return conditions


def bind_conditions(model: Model, conditions: Conditions | None, x_unit: str) -> Model:
    """The model with ``conditions`` and ``x_unit`` bound into its function (if it uses them)."""
    if not model.uses_conditions:
        return model
    return replace(model, function=partial(model.function, conditions=conditions, x_unit=x_unit))


@dataclass
class _Solution:
    values: dict[str, float]
    active_mask: np.ndarray
    success: bool
    status: int
    message: str
    nfev: int
    # Distinct end points of the screened starts (free values, best first): the basins the
    # multistart found, which seed the profile's conditional fits.
    basins: list[np.ndarray] = field(default_factory=list)


class _Residuals:
    """Weighted residuals ``sqrt(w) (model - y)`` and their Jacobian over the free parameters.

    Values and partial derivatives come from one model evaluation, cached for the ``jac`` call
    that ``least_squares`` makes at the same point right after ``fun``.
    """

    def __init__(self, model: Model, plan: _FitPlan, x: np.ndarray, y: np.ndarray, w: np.ndarray):
        self.model, self.plan, self.x, self.y = model, plan, x, y
        self.sqrt_w = np.sqrt(w)
        self._log_y = np.log(y) if plan.relative_errors else y
        self._predicted = y
        self._key: bytes | None = None
        self._partials: dict[str, np.ndarray] = {}

    def parameters(self, free_values: np.ndarray) -> dict[str, float]:
        values = dict(self.plan.fixed_values)
        values.update(zip(self.plan.free_names, map(float, free_values)))
        return values

    def fun(self, free_values: np.ndarray) -> np.ndarray:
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
        pairs = [self.plan.bounds[name] for name in self.plan.free_names]
        return np.array([b[0] for b in pairs]), np.array([b[1] for b in pairs])

    def least_squares_jac(self) -> Any:
        return self.jac if self.model.jacobian is not None else "2-point"


def _solve(
    model: Model,
    plan: _FitPlan,
    x: np.ndarray,
    y: np.ndarray,
    w: np.ndarray,
    starts: list[dict[str, float]],
    loss: str,
    f_scale: float,
) -> _Solution:
    """Screen the starts (on a subsample when the data are long), polish the best on all data."""
    x_span = float(np.ptp(x)) or 1.0
    p_count = len(plan.free_names)

    def run(problem: _Residuals, start: dict[str, float], max_nfev: int | None):
        lower, upper = problem.bounds_arrays()
        x0 = np.array([start[name] for name in plan.free_names], dtype=float)
        return least_squares(
            problem.fun, x0, jac=problem.least_squares_jac(), bounds=(lower, upper),
            method="trf", loss=loss, f_scale=f_scale,
            x_scale=_parameter_scales(model, plan, x0, x_span), max_nfev=max_nfev,
        )

    full = _Residuals(model, plan, x, y, w)
    ends = []
    if len(starts) == 1:
        best_start = starts[0]
    else:
        if x.size > 2 * _SCREEN_POINTS:
            keep = np.linspace(0, x.size - 1, _SCREEN_POINTS).round().astype(int)
            screen = _Residuals(model, plan, x[keep], y[keep], w[keep])
        else:
            screen = full
        best_cost, best_start = math.inf, starts[0]
        ends: list[tuple[float, np.ndarray]] = []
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
    return _Solution(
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


def _summarise(
    model: Model,
    plan: _FitPlan,
    x: np.ndarray,
    y: np.ndarray,
    w: np.ndarray,
    solution: _Solution,
    loss: str,
    f_scale: float,
    x_unit: str,
    curve_points: int,
    interval_method: str = "auto",
) -> FitResult:
    """Residuals, covariance, identifiability, intervals, information criteria and the curve."""
    problem = _Residuals(model, plan, x, y, w)
    free_values = np.array([solution.values[name] for name in plan.free_names])
    weighted = problem.fun(free_values)
    x_span = float(np.ptp(x)) or 1.0
    jacobian = problem.jacobian_for_covariance(
        free_values, _parameter_scales(model, plan, free_values, x_span))
    n, k = x.size, len(plan.free_names)

    irls = _robust_weights(loss, (weighted / f_scale) ** 2)
    s2 = np.sum(irls * weighted**2) / (n - k)
    covariance = _covariance(jacobian * np.sqrt(irls)[:, None], s2)
    stderr = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    stderr[~np.isfinite(np.diag(covariance))] = math.inf
    t_quantile = float(stdtrit(n - k, 0.975))

    estimates = []
    for p in model.parameters:
        value = solution.values[p.name]
        unit = p.unit_for(x_unit)
        if p.name not in plan.free_names:
            estimates.append(ParameterEstimate(p.name, value, None, None, None, True, None, unit))
            continue
        i = plan.free_names.index(p.name)
        structural = math.isfinite(stderr[i]) and bool(np.any(jacobian[:, i] != 0.0))
        identifiable = (
            structural
            and stderr[i] <= _identifiability_scale(p, value, x_span)
            and solution.active_mask[i] == 0
            and not _on_bound(value, plan.bounds[p.name])
        )
        reported_stderr = float(stderr[i]) if math.isfinite(stderr[i]) else None
        profiled = None
        if structural and _wants_profile(model, interval_method, loss, solution.success,
                                         identifiable):
            profiled = _profile(problem, model, plan, free_values, i, x_span,
                                t_quantile, s2, float(stderr[i]), solution.basins)
        if profiled is not None:
            estimates.append(ParameterEstimate(
                p.name, value, reported_stderr, profiled.low, profiled.high, False,
                profiled.bounded, unit, "profile", profiled.low is not None,
                profiled.high is not None,
            ))
            continue
        low = float(value - t_quantile * stderr[i]) if identifiable else None
        high = float(value + t_quantile * stderr[i]) if identifiable else None
        estimates.append(ParameterEstimate(
            p.name, value, reported_stderr, low, high, False, bool(identifiable), unit,
            "wald" if identifiable else None, True if identifiable else None,
            True if identifiable else None,
        ))

    ssr = float(np.sum(weighted**2))
    log_likelihood_term = n * math.log(ssr / n) if ssr > 0.0 else -math.inf
    residuals = y - _safe_curve(model, x, solution.values)
    curve_x = np.linspace(float(np.min(x)), float(np.max(x)), int(curve_points))
    return FitResult(
        model=model.name,
        x_unit=x_unit,
        loss=loss,
        parameters=estimates,
        correlation_names=list(plan.free_names),
        correlation=_correlation(covariance),
        residuals=residuals,
        rmse=float(np.sqrt(np.mean(residuals**2))),
        aic=log_likelihood_term + 2 * k,
        bic=log_likelihood_term + k * math.log(n),
        n_points=n,
        n_free=k,
        success=solution.success,
        status=solution.status,
        message=solution.message,
        nfev=solution.nfev,
        curve_x=curve_x,
        curve_y=_safe_curve(model, curve_x, solution.values),
        error_model="relative" if plan.relative_errors else "absolute",
    )


def _wants_profile(model: Model, interval_method: str, loss: str, success: bool,
                   wald_identifiable: bool) -> bool:
    """Whether a (structurally identifiable) free parameter gets a profile interval."""
    if interval_method == "wald" or loss != "linear" or not success:
        return False
    if interval_method == "profile":
        return True
    return model.interval_method == "profile" or not wald_identifiable


def _profile(problem: _Residuals, model: Model, plan: _FitPlan, free_values: np.ndarray,
             index: int, x_span: float, t_quantile: float, s2: float,
             stderr: float, basins: list[np.ndarray]) -> ProfileInterval | None:
    """Profile interval of free parameter ``index``; None when a conditional fit breaks down.

    The ``basins`` the fit's multistart found seed the conditional fits that confirm a limit.
    """
    name = plan.free_names[index]
    value = float(free_values[index])
    log_scale = model.parameter(name).lower >= 0.0 and value > 0.0
    half_width = t_quantile * stderr
    if log_scale:
        first_step = min(max(half_width / value, 1e-6), 1.0) if half_width > 0.0 else 0.5
    else:
        first_step = half_width if half_width > 0.0 else 0.1 * x_span
    jacobian = problem.jac if model.jacobian is not None else None
    try:
        return profile_interval(
            problem.fun, free_values, index, problem.bounds_arrays(), t_quantile**2 * s2,
            scales=_parameter_scales(model, plan, free_values, x_span), first_step=first_step,
            log_scale=log_scale, jacobian=jacobian,
            restarts=basins)
    except (ProfileError, ValueError, ArithmeticError, np.linalg.LinAlgError):
        return None


def _failed_result(
    model: Model,
    plan: _FitPlan,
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
        curve_x=curve_x, curve_y=_safe_curve(model, curve_x, start),
    )


def _resolve_model(model: Model | str) -> Model:
    if isinstance(model, Model):
        return model
    try:
        return get_model(model)
    except KeyError as exc:
        raise ValueError(f"model: {exc.args[0]}") from None


def _validated_data(x: Any, y: Any, weights: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    arrays = {}
    for field_name, given in (("x", x), ("y", y)):
        try:
            array = np.asarray(given, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{field_name} must be a 1-D sequence of numbers") from None
        if array.ndim != 1:
            raise ValueError(f"{field_name} must be 1-D, got shape {array.shape}")
        bad = np.nonzero(~np.isfinite(array))[0]
        if bad.size:
            raise ValueError(f"{field_name} has non-finite values, first at index {int(bad[0])}")
        arrays[field_name] = array
    xs, ys = arrays["x"], arrays["y"]
    if xs.size != ys.size:
        raise ValueError(f"x and y must have the same length, got {xs.size} and {ys.size}")
    if xs.size and float(np.ptp(xs)) == 0.0:
        raise ValueError("x: all points have the same x; a curve cannot be fitted")
    if weights is None:
        return xs, ys, np.ones(xs.size)
    try:
        ws = np.asarray(weights, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("weights must be a 1-D sequence of numbers") from None
    if ws.shape != xs.shape:
        raise ValueError(
            f"weights must have the same length as x ({xs.size}), got shape {ws.shape}")
    bad = np.nonzero(~(np.isfinite(ws) & (ws > 0.0)))[0]
    if bad.size:
        raise ValueError(f"weights must be finite and > 0, first bad at index {int(bad[0])}")
    return xs, ys, ws


def _number(value: Any, what: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {value!r}") from None
    if math.isnan(number):
        raise ValueError(f"{what} must not be NaN")
    return number


def _require_within(name: str, what: str, value: float, bounds: tuple[float, float]) -> None:
    lower, upper = bounds
    if not lower <= value <= upper:
        raise ValueError(
            f"{what} of parameter {name!r} is {value}, outside its bounds [{lower}, {upper}]")


def _f_scale(loss: str, given: float | None, x: np.ndarray, y: np.ndarray, w: np.ndarray) -> float:
    """Soft threshold between inliers and outliers for robust losses, in weighted-residual units.

    Estimated as the noise level from the median absolute difference of neighbouring points
    (``1.4826 MAD / sqrt 2``), robust to the outliers themselves and to the curve's slope.
    """
    if given is not None:
        value = _number(given, "f_scale")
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


def _robust_weights(loss: str, z: np.ndarray) -> np.ndarray:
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


def _covariance(jacobian: np.ndarray, s2: float) -> np.ndarray:
    """``s2 (J^T J)^-1`` by SVD of the column-scaled J; variances along null directions are inf."""
    k = jacobian.shape[1]
    if not np.all(np.isfinite(jacobian)) or not math.isfinite(s2):
        return np.full((k, k), np.inf)
    norms = np.linalg.norm(jacobian, axis=0)
    usable = norms > 0.0
    covariance = np.full((k, k), np.nan)
    covariance[~usable, ~usable] = np.inf
    if not np.any(usable):
        return covariance
    scaled = jacobian[:, usable] / norms[usable]
    _, singular, vt = np.linalg.svd(scaled, full_matrices=False)
    keep = singular > _RANK_RCOND * singular[0]
    v_kept = vt[keep].T / singular[keep]
    sub = s2 * (v_kept @ v_kept.T) / np.outer(norms[usable], norms[usable])
    null_loading = np.abs(vt[~keep]).max(axis=0) if np.any(~keep) else np.zeros(scaled.shape[1])
    sub[np.ix_(null_loading > _NULL_LOADING, null_loading > _NULL_LOADING)] = np.inf
    idx = np.nonzero(usable)[0]
    covariance[np.ix_(idx, idx)] = sub
    return covariance


def _correlation(covariance: np.ndarray) -> np.ndarray:
    diagonal = np.diag(covariance)
    with np.errstate(all="ignore"):
        sd = np.sqrt(np.where(np.isfinite(diagonal) & (diagonal > 0.0), diagonal, np.nan))
        correlation = covariance / np.outer(sd, sd)
    correlation[~np.isfinite(correlation)] = np.nan
    return np.clip(correlation, -1.0, 1.0)


def _identifiability_scale(p: Parameter, value: float, x_span: float) -> float:
    """Size a parameter's standard error is compared with (see the module docstring)."""
    return abs(value) if p.lower >= 0.0 else x_span


def _on_bound(value: float, bounds: tuple[float, float]) -> bool:
    lower, upper = bounds
    width = upper - lower if math.isfinite(upper - lower) else max(abs(value), 1.0)
    tolerance = 1e-9 * width
    return (math.isfinite(lower) and value - lower <= tolerance) or (
        math.isfinite(upper) and upper - value <= tolerance
    )


def _parameter_scales(model: Model, plan: _FitPlan, x0: np.ndarray, x_span: float) -> np.ndarray:
    """Typical size of each free parameter, so that the trust region treats them alike."""
    scales = []
    for name, value in zip(plan.free_names, x0):
        p = model.parameter(name)
        scales.append(abs(value) if p.lower >= 0.0 and value != 0.0 else 0.1 * x_span)
    return np.array(scales)


def _safe_curve(model: Model, curve_x: np.ndarray, values: Mapping[str, float]) -> np.ndarray:
    try:
        return np.asarray(model.function(curve_x, **values), dtype=float)
    except (ValueError, ArithmeticError):
        return np.full(curve_x.size, np.nan)


def _json_float(value: float | None) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _json_array(array: np.ndarray) -> list:
    array = np.asarray(array, dtype=float)
    if array.ndim == 1:
        return [_json_float(v) for v in array.tolist()]
    return [_json_array(row) for row in array]
