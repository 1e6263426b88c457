"""The fit plan and the checks on a fit's options and data, before anything is solved.

Why a module of its own: single and joint fits, and a service that rejects bad options when
they are submitted (:func:`check_fit_options`), must raise the same ``ValueError`` for the same
mistake. Everything here is cheap and needs no solve.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

import numpy as np

from worker.models.conditions import Conditions
from worker.models.registry import Model, get_model, missing_conditions

LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
INTERVAL_METHODS = ("auto", "wald", "profile")
ERROR_MODELS = ("absolute", "relative")


@dataclass(frozen=True)
class FitPlan:
    """Which parameters are free, their bounds, the fixed values and user starting values.

    ``relative_errors`` says whether residuals are taken in ``ln y`` (error model "relative").
    """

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
    ) -> FitPlan:
        """Check the parameter options against ``model`` and ``n_points`` data; ``ValueError``."""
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
            lower = number(pair[0], f"bounds for parameter {p.name!r}: lower")
            upper = number(pair[1], f"bounds for parameter {p.name!r}: upper")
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
            value = number(fixed.get(p.name, p.default), f"fixed value of parameter {p.name!r}")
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
            value = number(value, f"initial value of parameter {name!r}")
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

    def with_error_model(self, error_model: str) -> FitPlan:
        """This plan with residuals in ``ln y`` when ``error_model`` is "relative"."""
        return replace(self, relative_errors=error_model == "relative")

    def bounds_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) arrays over the free parameters, in ``free_names`` order."""
        pairs = [self.bounds[name] for name in self.free_names]
        return np.array([b[0] for b in pairs]), np.array([b[1] for b in pairs])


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
    check_loss(loss)
    model = resolve_model(model)
    FitPlan.build(model, fixed, free, initial, bounds, n_points=sys.maxsize)
    if conditions is not None:
        checked_conditions(model, conditions, x_unit)


def check_loss(loss: str) -> None:
    """``ValueError`` unless ``loss`` is one of ``LOSSES``."""
    if loss not in LOSSES:
        raise ValueError(f"loss must be one of {list(LOSSES)}, got {loss!r}")


def check_error_model(error_model: str) -> None:
    """``ValueError`` unless ``error_model`` is one of ``ERROR_MODELS``."""
    if error_model not in ERROR_MODELS:
        raise ValueError(f"error_model must be one of {list(ERROR_MODELS)}, got {error_model!r}")


def check_interval_method(interval_method: str, loss: str) -> None:
    """``ValueError`` unless ``interval_method`` is known and, for "profile", the loss linear."""
    if interval_method not in INTERVAL_METHODS:
        raise ValueError(f"interval_method must be one of {list(INTERVAL_METHODS)}, "
                         f"got {interval_method!r}")
    if interval_method == "profile" and loss != "linear":
        raise ValueError("interval_method 'profile' needs loss='linear' (the profile follows "
                         "the sum of squares)")


def resolve_model(model: Model | str) -> Model:
    """``model`` itself, or the registered model of that name (``ValueError`` if unknown)."""
    if isinstance(model, Model):
        return model
    try:
        return get_model(model)
    except KeyError as exc:
        raise ValueError(f"model: {exc.args[0]}") from None


def checked_conditions(model: Model, conditions: Any, x_unit: str | None) -> Conditions | None:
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


def validated_data(x: Any, y: Any, weights: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x``, ``y`` and the weights (ones when ``None``) as float arrays; ``ValueError`` if bad."""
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


def number(value: Any, what: str) -> float:
    """``value`` as a float; ``ValueError`` naming ``what`` when it is not a number or NaN."""
    try:
        result = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {value!r}") from None
    if math.isnan(result):
        raise ValueError(f"{what} must not be NaN")
    return result


def _require_within(name: str, what: str, value: float, bounds: tuple[float, float]) -> None:
    lower, upper = bounds
    if not lower <= value <= upper:
        raise ValueError(
            f"{what} of parameter {name!r} is {value}, outside its bounds [{lower}, {upper}]")
