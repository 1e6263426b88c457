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
AIC/BIC follow the rules of :mod:`worker.models.fitting` with those ``N`` and ``P``.
Starting values: each dataset is first fitted alone; a shared parameter starts at the median
of those fits, a per-dataset one at its own fit's value.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.special import stdtrit

from worker.models.fitting import (
    ERROR_MODELS,
    LOSSES,
    ParameterEstimate,
    _checked_conditions,
    _correlation,
    _covariance,
    _f_scale,
    _FitPlan,
    _identifiability_scale,
    _json_array,
    _json_float,
    _on_bound,
    _parameter_scales,
    _Residuals,
    _resolve_model,
    _robust_weights,
    _safe_curve,
    _validated_data,
    bind_conditions,
    fit_model,
)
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
        return {p.name: p.value for p in self.parameters}

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "n_points": int(self.n_points),
            "rmse": _json_float(self.rmse),
            "parameters": [dict(_estimate_dict(p), shared=p.name in self.shared_names)
                           for p in self.parameters],
            "residuals": _json_array(self.residuals),
            "curve": {"x": _json_array(self.curve_x), "y": _json_array(self.curve_y)},
        }


@dataclass
class JointFitResult:
    model: str
    x_unit: str
    loss: str
    error_model: str
    shared_names: tuple[str, ...]
    shared: list[ParameterEstimate]
    datasets: list[JointDatasetResult]
    correlation_names: list[str]
    correlation: np.ndarray
    rmse: float
    aic: float
    bic: float
    n_points: int
    n_free: int
    success: bool
    status: int | None
    message: str
    nfev: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "x_unit": self.x_unit,
            "loss": self.loss,
            "error_model": self.error_model,
            "shared_names": list(self.shared_names),
            "shared": [_estimate_dict(p) for p in self.shared],
            "datasets": [d.to_dict() for d in self.datasets],
            "correlation": {"names": list(self.correlation_names),
                            "matrix": _json_array(self.correlation)},
            "rmse": _json_float(self.rmse),
            "aic": _json_float(self.aic),
            "bic": _json_float(self.bic),
            "n_points": int(self.n_points),
            "n_free": int(self.n_free),
            "success": bool(self.success),
            "status": None if self.status is None else int(self.status),
            "message": str(self.message),
            "nfev": int(self.nfev),
        }


def _estimate_dict(p: ParameterEstimate) -> dict[str, Any]:
    return {
        "name": p.name, "value": _json_float(p.value), "stderr": _json_float(p.stderr),
        "ci95_low": _json_float(p.ci95_low), "ci95_high": _json_float(p.ci95_high),
        "fixed": p.fixed, "identifiable": p.identifiable, "unit": p.unit,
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
) -> JointFitResult:
    """Fit ``model`` to all ``datasets`` at once, ``shared`` parameters common to all.

    ``datasets`` are :class:`JointDataset` or mappings with keys ``x``, ``y`` and optionally
    ``conditions``, ``weights``, ``label``. ``fixed``/``free``/``initial``/``bounds`` are as in
    ``fit_model`` and apply to every dataset (``initial`` seeds every dataset's value).
    ``ValueError`` for invalid input (a shared name that is not a free parameter, fewer than
    two datasets, missing conditions, ...); numerical trouble gives ``success=False``.
    """
    model = _resolve_model(model)
    if loss not in LOSSES:
        raise ValueError(f"loss must be one of {list(LOSSES)}, got {loss!r}")
    if error_model not in ERROR_MODELS:
        raise ValueError(f"error_model must be one of {list(ERROR_MODELS)}, got {error_model!r}")
    items = [_dataset(d, i) for i, d in enumerate(_listed(datasets))]
    if len(items) < 2:
        raise ValueError("datasets: a joint fit needs at least two datasets")
    labels = [d.label for d in items]
    if len(set(labels)) != len(labels):
        raise ValueError(f"datasets: labels must be unique, got {labels}")
    shared = tuple([shared] if isinstance(shared, str) else shared)
    total = 0
    prepared = []
    for d in items:
        xs, ys, ws = _validated_data(d.x, d.y, d.weights)
        if error_model == "relative" and np.any(ys <= 0):
            raise ValueError(f"dataset {d.label!r}: y must be > 0 for relative errors")
        conditions = _checked_conditions(model, d.conditions, x_unit)
        prepared.append((d, xs, ys, ws, conditions))
        total += xs.size
    plan = _FitPlan.build(model, fixed, free, initial, bounds, n_points=total)
    for name in shared:
        if name not in plan.free_names:
            raise ValueError(f"shared: {name!r} is not a free parameter of model {model.name}; "
                             f"free ones are {list(plan.free_names)}")
    local = tuple(n for n in plan.free_names if n not in shared)
    n_params = len(shared) + len(local) * len(items)
    if total < n_params + 1:
        raise ValueError(f"{total} points in all is too few for {n_params} free parameters")
    from dataclasses import replace

    plan = replace(plan, relative_errors=error_model == "relative")

    problems, singles = [], []
    for d, xs, ys, ws, conditions in prepared:
        bound = bind_conditions(model, conditions, x_unit)
        problems.append(_Residuals(bound, plan, xs, ys, ws))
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
    scales = _scales(model, plan, index, x0, x_span)
    log_y_all = np.concatenate([np.log(p.y) if plan.relative_errors else p.y for p in problems])
    w_all = np.concatenate([p.sqrt_w**2 for p in problems])
    x_all = np.concatenate([p.x for p in problems])
    scale = _f_scale(loss, f_scale, x_all, log_y_all, w_all)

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
    return _summarise(model, plan, index, problems, theta, weighted, jacobian, active, loss,
                      scale, x_unit, curve_points, success, status, message, nfev, error_model,
                      [d.label for d in items])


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


def _scales(model, plan, index, x0, x_span):
    out = np.empty(index.size)
    for j in range(index.size):
        name = index.name(j)
        sub = replace_plan_names(plan, (name,))
        out[j] = _parameter_scales(model, sub, np.array([x0[j]]), x_span)[0]
    return out


def replace_plan_names(plan: _FitPlan, names: tuple[str, ...]) -> _FitPlan:
    from dataclasses import replace

    return replace(plan, free_names=names)


def _summarise(model, plan, index, problems, theta, weighted, jacobian, active, loss, f_scale,
               x_unit, curve_points, success, status, message, nfev, error_model, labels):
    n, k = sum(p.x.size for p in problems), index.size
    finite = bool(np.all(np.isfinite(weighted)))
    if finite:
        irls = _robust_weights(loss, (weighted / f_scale) ** 2)
        s2 = float(np.sum(irls * weighted**2) / (n - k))
        covariance = _covariance(jacobian * np.sqrt(irls)[:, None], s2)
    else:
        covariance = np.full((k, k), np.inf)
    diagonal = np.diag(covariance)
    stderr = np.sqrt(np.clip(np.where(np.isfinite(diagonal), diagonal, 0.0), 0.0, None))
    stderr[~np.isfinite(diagonal)] = math.inf
    t_quantile = float(stdtrit(n - k, 0.975))
    x_span = float(max(np.ptp(p.x) for p in problems)) or 1.0

    def estimate(j: int) -> ParameterEstimate:
        name = index.name(j)
        p = model.parameter(name)
        value = float(theta[j])
        identifiable = (
            finite and math.isfinite(stderr[j])
            and stderr[j] <= _identifiability_scale(p, value, x_span)
            and active[j] == 0 and not _on_bound(value, plan.bounds[name])
            and bool(np.any(jacobian[:, j] != 0.0))
        )
        half = t_quantile * stderr[j]
        return ParameterEstimate(
            name, value, float(stderr[j]) if math.isfinite(stderr[j]) else None,
            value - half if identifiable else None, value + half if identifiable else None,
            False, bool(identifiable), p.unit_for(x_unit))

    shared = [estimate(j) for j in range(len(index.shared))]
    results = []
    residual_all = []
    for kk, (problem, label) in enumerate(zip(problems, labels)):
        params = []
        for p in model.parameters:
            if p.name in plan.free_names:
                params.append(estimate(index.column(p.name, kk)))
            else:
                params.append(ParameterEstimate(p.name, plan.fixed_values[p.name], None, None,
                                                None, True, None, p.unit_for(x_unit)))
        values = {e.name: e.value for e in params}
        residuals = problem.y - _safe_curve(problem.model, problem.x, values)
        residual_all.append(residuals)
        curve_x = np.linspace(float(np.min(problem.x)), float(np.max(problem.x)),
                              int(curve_points))
        results.append(JointDatasetResult(
            label, params, index.shared, residuals, float(np.sqrt(np.mean(residuals**2))),
            int(problem.x.size), curve_x, _safe_curve(problem.model, curve_x, values)))
    residuals = np.concatenate(residual_all)
    ssr = float(np.sum(weighted**2)) if finite else math.nan
    term = n * math.log(ssr / n) if finite and ssr > 0.0 else (-math.inf if finite else math.nan)
    return JointFitResult(
        model=model.name, x_unit=x_unit, loss=loss, error_model=error_model,
        shared_names=index.shared, shared=shared, datasets=results,
        correlation_names=[index.label(j, labels) for j in range(k)],
        correlation=_correlation(covariance),
        rmse=float(np.sqrt(np.mean(residuals**2))), aic=term + 2 * k,
        bic=term + k * math.log(n), n_points=n, n_free=k, success=success and finite,
        status=status, message=message, nfev=nfev,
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
