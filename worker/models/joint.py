"""Joint fit of one model to several experiments that share some parameters.

Runs on the same oil at different rates, say, share the deposition kinetics while each has its
own onset or plateau: single runs often cannot separate such parameters, several together can.
Each dataset has its own ``x``, ``y``, optional ``weights`` and ``conditions``; the parameters
named in ``shared`` take one value for all datasets, the other free parameters one value per
dataset, and the fixed ones their fixed value everywhere.

The residual vector is the datasets' residuals stacked (each as in ``fit_model``: absolute or
relative errors, weights, robust loss), solved by one bounded ``least_squares``. The covariance
is ``s^2 (J^T W J)^-1`` of the stacked problem with ``s^2 = sum(W r^2)/(N - P)`` (``N`` points
in all, ``P`` shared plus per-dataset free parameters); intervals, identifiability flags and
AIC/BIC follow the rules of :mod:`worker.models.fitting` with those ``N`` and ``P``, through
the same pieces (:mod:`worker.models.fitting.uncertainty`), so a joint fit's estimates carry
``interval_method`` and the ``ci95_*_bounded`` flags and get profile intervals like a single
fit's (``interval_method`` "auto", "wald" or "profile").
Starting values: each dataset is first fitted alone; a shared parameter starts at the median
of those fits, a per-dataset one at its own fit's value.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from worker.models.fitting import fit_model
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
from worker.models.fitting.result import (
    FitSummary,
    ParameterEstimate,
    information_criteria,
    json_array,
    json_float,
)
from worker.models.fitting.solve import Residuals, curve_values, parameter_scale, robust_scale
from worker.models.fitting.uncertainty import SolvedProblem, Uncertainty
from worker.models.registry import Model


@dataclass(frozen=True)
class JointDataset:
    """One curve of a joint fit."""

    x: Any
    y: Any
    conditions: Any = None
    weights: Any = None
    label: str | None = None


@dataclass
class JointDatasetResult:
    """One dataset's part of a joint fit: all its parameter values, residuals and curve."""

    label: str
    parameters: list[ParameterEstimate]
    shared_names: tuple[str, ...]
    residuals: np.ndarray
    rmse: float
    n_points: int
    curve_x: np.ndarray
    curve_y: np.ndarray

    @property
    def values(self) -> dict[str, float]:
        """All parameter values of this dataset by name, shared and fixed ones included."""
        return {p.name: p.value for p in self.parameters}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary; each parameter as a single fit reports it, plus ``shared``."""
        return {
            "label": self.label,
            "n_points": int(self.n_points),
            "rmse": json_float(self.rmse),
            "parameters": [dict(p.to_dict(), shared=p.name in self.shared_names)
                           for p in self.parameters],
            "residuals": json_array(self.residuals),
            "curve": {"x": json_array(self.curve_x), "y": json_array(self.curve_y)},
        }


@dataclass(kw_only=True)
class JointFitResult(FitSummary):
    """Everything a joint fit reports. ``to_dict()`` is JSON-safe (no NaN or inf).

    ``shared`` are the estimates of the ``shared_names`` (also in every dataset's parameters);
    the criteria and correlations are those of the stacked problem.
    """

    shared_names: tuple[str, ...]
    shared: list[ParameterEstimate]
    datasets: list[JointDatasetResult]

    def to_dict(self) -> dict[str, Any]:
        """The JSON-safe report of the joint fit (what the API stores and shows)."""
        return {
            **self.header_dict(),
            "shared_names": list(self.shared_names),
            "shared": [p.to_dict() for p in self.shared],
            "datasets": [d.to_dict() for d in self.datasets],
            "correlation": self.correlation_dict(),
            **self.outcome_dict(),
        }


def fit_joint(
    model: Model | str,
    datasets: Iterable[JointDataset | Mapping[str, Any]],
    shared: Iterable[str],
    *,
    fixed: Mapping[str, float] | None = None,
    free: Iterable[str] | None = None,
    initial: Mapping[str, float] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    loss: str = "linear",
    error_model: str = "absolute",
    x_unit: str = "s",
    curve_points: int = 200,
    f_scale: float | None = None,
    interval_method: str = "auto",
) -> JointFitResult:
    """Fit ``model`` to all ``datasets`` at once, ``shared`` parameters common to all.

    ``datasets`` are :class:`JointDataset` or mappings with keys ``x``, ``y`` and optionally
    ``conditions``, ``weights``, ``label``. ``fixed``/``free``/``initial``/``bounds`` are as in
    ``fit_model`` and apply to every dataset (``initial`` seeds every dataset's value);
    ``interval_method`` ("auto", "wald" or "profile") chooses the 95 % intervals as in
    ``fit_model``, profiles running over the whole stacked problem.
    ``ValueError`` for invalid input (a shared name that is not a free parameter, fewer than
    two datasets, missing conditions, ...); numerical trouble gives ``success=False``.
    """
    model = resolve_model(model)
    check_loss(loss)
    check_error_model(error_model)
    check_interval_method(interval_method, loss)
    items = [_dataset(d, i) for i, d in enumerate(_listed(datasets))]
    if len(items) < 2:
        raise ValueError("datasets: a joint fit needs at least two datasets")
    labels = [d.label or f"dataset {i}" for i, d in enumerate(items)]   # (_dataset labels each)
    if len(set(labels)) != len(labels):
        raise ValueError(f"datasets: labels must be unique, got {labels}")
    shared = tuple([shared] if isinstance(shared, str) else shared)
    total = 0
    prepared = []
    for d in items:
        xs, ys, ws = validated_data(d.x, d.y, d.weights)
        if error_model == "relative" and np.any(ys <= 0):
            raise ValueError(f"dataset {d.label!r}: y must be > 0 for relative errors")
        conditions = checked_conditions(model, d.conditions, x_unit)
        prepared.append((d, xs, ys, ws, conditions))
        total += xs.size
    plan = FitPlan.build(model, fixed, free, initial, bounds, n_points=total)
    for name in shared:
        if name not in plan.free_names:
            raise ValueError(f"shared: {name!r} is not a free parameter of model {model.name}; "
                             f"free ones are {list(plan.free_names)}")
    local = tuple(n for n in plan.free_names if n not in shared)
    n_params = len(shared) + len(local) * len(items)
    if total < n_params + 1:
        raise ValueError(f"{total} points in all is too few for {n_params} free parameters")
    plan = plan.with_error_model(error_model)

    problems, singles = [], []
    for d, xs, ys, ws, conditions in prepared:
        bound = bind_conditions(model, conditions, x_unit)
        problems.append(Residuals(bound, plan, xs, ys, ws))
        try:
            single = fit_model(model, xs, ys, fixed=fixed, free=free, initial=initial,
                               bounds=bounds, loss=loss, x_unit=x_unit, curve_points=2,
                               weights=ws, f_scale=f_scale, error_model=error_model,
                               conditions=conditions, interval_method="wald")
            singles.append(single.values)
        except ValueError as exc:
            raise ValueError(f"dataset {d.label!r}: {exc}") from None

    index = _Index(shared, local, len(items))
    x0 = np.empty(index.size)
    for j, name in enumerate(shared):
        x0[j] = float(np.median([v[name] for v in singles]))
        x0[j] = min(max(x0[j], plan.bounds[name][0]), plan.bounds[name][1])
    for k, values in enumerate(singles):
        for name in local:
            x0[index.column(name, k)] = values[name]
    lower = np.array([plan.bounds[index.name(j)][0] for j in range(index.size)])
    upper = np.array([plan.bounds[index.name(j)][1] for j in range(index.size)])
    x_span = float(max(np.ptp(p.x) for p in problems)) or 1.0
    scales = _scales(model, index, x0, x_span)
    log_y_all = np.concatenate([np.log(p.y) if plan.relative_errors else p.y for p in problems])
    w_all = np.concatenate([p.sqrt_w**2 for p in problems])
    x_all = np.concatenate([p.x for p in problems])
    scale = robust_scale(loss, f_scale, x_all, log_y_all, w_all)

    def fun(theta: np.ndarray) -> np.ndarray:
        return np.concatenate([p.fun(index.dataset_vector(theta, k, plan.free_names))
                               for k, p in enumerate(problems)])

    def jac(theta: np.ndarray) -> np.ndarray:
        blocks = []
        for k, p in enumerate(problems):
            values = index.dataset_vector(theta, k, plan.free_names)
            local_scales = np.array([scales[index.column(n, k)] for n in plan.free_names])
            block = p.jacobian_for_covariance(values, local_scales)
            full = np.zeros((p.x.size, index.size))
            for i, name in enumerate(plan.free_names):
                full[:, index.column(name, k)] += block[:, i]
            blocks.append(full)
        return np.vstack(blocks)

    with np.errstate(all="ignore"):
        try:
            result = least_squares(fun, x0, jac=jac, bounds=(lower, upper), method="trf",
                                   loss=loss, f_scale=scale, x_scale=scales)
            theta, success = result.x, bool(result.success) and bool(np.isfinite(result.cost))
            status, message, nfev = int(result.status), str(result.message), int(result.nfev)
            active = np.asarray(result.active_mask)
            weighted = fun(theta)
            jacobian = jac(theta)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            theta, success, status = x0, False, None
            message, nfev = f"fit failed: {type(exc).__name__}: {exc}", 0
            active = np.zeros(index.size)
            weighted = np.full(total, np.nan)
            jacobian = np.full((total, index.size), np.nan)
        finite = bool(np.all(np.isfinite(weighted)))
        solved = SolvedProblem(
            residuals=fun, analytic_jacobian=jac if model.jacobian is not None else None,
            theta=theta, lower=lower, upper=upper, scales=_scales(model, index, theta, x_span),
            weighted=weighted, jacobian=jacobian, active_mask=active,
            success=success and finite)
        uncertainty = Uncertainty(solved, model, [index.name(j) for j in range(index.size)],
                                  loss=loss, f_scale=scale, interval_method=interval_method,
                                  x_span=x_span, x_unit=x_unit)
        estimates = [uncertainty.estimate(j) for j in range(index.size)]
    return _summarise(model, plan, index, problems, uncertainty, estimates, x_unit,
                      curve_points, status, message, nfev, error_model, labels)


class _Index:
    """Column layout of the joint parameter vector: shared first, then each dataset's locals."""

    def __init__(self, shared: tuple[str, ...], local: tuple[str, ...], n_sets: int):
        self.shared, self.local, self.n_sets = shared, local, n_sets
        self.size = len(shared) + len(local) * n_sets

    def column(self, name: str, k: int) -> int:
        if name in self.shared:
            return self.shared.index(name)
        return len(self.shared) + k * len(self.local) + self.local.index(name)

    def name(self, j: int) -> str:
        if j < len(self.shared):
            return self.shared[j]
        return self.local[(j - len(self.shared)) % len(self.local)]

    def label(self, j: int, labels: list[str]) -> str:
        if j < len(self.shared):
            return self.shared[j]
        k = (j - len(self.shared)) // len(self.local)
        return f"{self.name(j)}[{labels[k]}]"

    def dataset_vector(self, theta: np.ndarray, k: int, names: tuple[str, ...]) -> np.ndarray:
        return np.array([theta[self.column(n, k)] for n in names])


def _scales(model: Model, index: _Index, theta: np.ndarray, x_span: float) -> np.ndarray:
    """Typical size of each joint column (:func:`parameter_scale` of its parameter)."""
    return np.array([parameter_scale(model.parameter(index.name(j)), float(theta[j]), x_span)
                     for j in range(index.size)])


def _summarise(model: Model, plan: FitPlan, index: _Index, problems: list[Residuals],
               uncertainty: Uncertainty, estimates: list[ParameterEstimate], x_unit: str,
               curve_points: int, status: int | None, message: str, nfev: int,
               error_model: str, labels: list[str]) -> JointFitResult:
    """Per-dataset parameters, residuals and curves, and the joint fit's criteria."""
    solved = uncertainty.problem
    n, k = solved.weighted.size, index.size
    results = []
    residual_all = []
    for kk, (problem, label) in enumerate(zip(problems, labels)):
        params = [estimates[index.column(p.name, kk)] if p.name in plan.free_names
                  else ParameterEstimate.held(p, plan.fixed_values[p.name], x_unit)
                  for p in model.parameters]
        values = {e.name: e.value for e in params}
        residuals = problem.y - curve_values(problem.model, problem.x, values)
        residual_all.append(residuals)
        curve_x = np.linspace(float(np.min(problem.x)), float(np.max(problem.x)),
                              int(curve_points))
        results.append(JointDatasetResult(
            label, params, index.shared, residuals, float(np.sqrt(np.mean(residuals**2))),
            int(problem.x.size), curve_x, curve_values(problem.model, curve_x, values)))
    residuals = np.concatenate(residual_all)
    aic, bic = information_criteria(float(np.sum(solved.weighted**2)), n, k)
    return JointFitResult(
        model=model.name, x_unit=x_unit, loss=uncertainty.loss, error_model=error_model,
        shared_names=index.shared, shared=estimates[:len(index.shared)], datasets=results,
        correlation_names=[index.label(j, labels) for j in range(k)],
        correlation=uncertainty.correlation(),
        rmse=float(np.sqrt(np.mean(residuals**2))), aic=aic, bic=bic, n_points=n, n_free=k,
        success=solved.success, status=status, message=message, nfev=nfev,
    )


def _listed(datasets: Any) -> list:
    if isinstance(datasets, (str, bytes, Mapping)) or not isinstance(datasets, Iterable):
        raise ValueError("datasets must be a list of datasets")
    return list(datasets)


def _dataset(d: Any, i: int) -> JointDataset:
    if isinstance(d, JointDataset):
        item = d
    elif isinstance(d, Mapping):
        unknown = sorted(set(d) - {"x", "y", "conditions", "weights", "label"})
        if unknown or "x" not in d or "y" not in d:
            raise ValueError(f"datasets[{i}]: needs keys 'x' and 'y' (and optionally "
                             f"'conditions', 'weights', 'label'); unknown {unknown}")
        item = JointDataset(**d)
    else:
        raise ValueError(f"datasets[{i}] must be a JointDataset or a mapping")
    if item.label is None:
        item = JointDataset(item.x, item.y, item.conditions, item.weights, f"dataset {i}")
    return item
