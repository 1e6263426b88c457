"""Declarative catalogue of fittable models: what a model's parameters are and how to start a fit.

A new model (Civan power law, deep-bed filtration, Wang-Civan, the diagnostic forms) is added by
writing its function ``f(x, **parameters) -> y`` (optionally an analytic Jacobian and a start
proposer) and registering one :class:`Model` here; the fitter needs no change.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from worker.models import initial_guesses
from worker.models.single_cell import single_cell, single_cell_jacobian
from worker.models.slim_tube import long_tube, long_tube_jacobian, slim_tube, slim_tube_jacobian

ModelFunction = Callable[..., np.ndarray]
# Returns (values, {parameter name: d values / d parameter}) for every parameter of the model.
JacobianFunction = Callable[..., tuple[np.ndarray, dict[str, np.ndarray]]]
# Proposes starting points (first = best guess) from the data; may leave parameters out.
StartProposer = Callable[[np.ndarray, np.ndarray], list[dict[str, float]]]

# Smallest value a strictly positive time-like parameter may take (tau, T > 0), in x units.
POSITIVE_FLOOR = 1e-12


@dataclass(frozen=True)
class Parameter:
    """One model parameter: default value, bounds (inclusive) and whether it carries the x unit.

    ``unit_time_like`` parameters are in the unit of the independent variable ("s" or "PV") and
    are reported with it; the others are dimensionless.
    """

    name: str
    unit_time_like: bool
    default: float
    lower: float
    upper: float
    description: str

    def __post_init__(self) -> None:
        if not self.lower < self.upper:
            raise ValueError(
                f"parameter {self.name}: lower {self.lower} must be < upper {self.upper}")
        if not self.lower <= self.default <= self.upper:
            raise ValueError(f"parameter {self.name}: default {self.default} outside its bounds")


@dataclass(frozen=True)
class Model:
    """A fittable model: ``function(x, **{p.name: value})`` returns y (K/K_init)."""

    name: str
    title: str
    function: ModelFunction
    parameters: tuple[Parameter, ...]
    fixed_by_default: frozenset[str] = frozenset()
    jacobian: JacobianFunction | None = None
    propose_starts: StartProposer | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        unknown = self.fixed_by_default - set(self.parameter_names)
        if unknown:
            raise ValueError(f"model {self.name}: fixed_by_default names unknown {sorted(unknown)}")

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def parameter(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(
            f"model {self.name} has no parameter {name!r}; it has {list(self.parameter_names)}")


_K_FIN = Parameter(
    "k_fin_ratio", False, 0.5, 0.001, 1.0, "final to initial permeability, K_fin/K_init"
)
_TAU = Parameter(
    "tau", True, 1.0, POSITIVE_FLOOR, math.inf, "duration of one cell's decline (15)"
)
_T = Parameter(
    "T", True, 1.0, POSITIVE_FLOOR, math.inf,
    "time for the precipitate front to cross the tube (1 PV when x is pore volumes injected)",
)
# alpha, tau and t_onset enter (15) and (21) only through 2 alpha/tau and alpha (1 + 2 t_onset/tau):
# free at most two of the three, or the fit reports them as not identifiable.
_ALPHA = Parameter("alpha", False, 3.0, 0.1, 20.0, "steepness of the single-cell tanh (paper: 3)")
_T_ONSET = Parameter(
    "t_onset", True, 0.0, -math.inf, math.inf, "start of the decline (front enters the tube)"
)

MODELS: dict[str, Model] = {
    m.name: m
    for m in (
        Model(
            name="slim_tube",
            title="Slim tube, closed form (21)",
            function=slim_tube,
            parameters=(_K_FIN, _TAU, _T, _ALPHA, _T_ONSET),
            fixed_by_default=frozenset({"alpha", "t_onset"}),
            jacobian=slim_tube_jacobian,
            propose_starts=initial_guesses.slim_tube_starts,
        ),
        Model(
            name="long_tube",
            title="Long tube limit (22)",
            function=long_tube,
            parameters=(_K_FIN, _T, _T_ONSET),
            fixed_by_default=frozenset({"t_onset"}),
            jacobian=long_tube_jacobian,
            propose_starts=initial_guesses.long_tube_starts,
        ),
        Model(
            name="single_cell",
            title="Single cell (15)",
            function=single_cell,
            parameters=(_K_FIN, _TAU, _ALPHA, _T_ONSET),
            fixed_by_default=frozenset({"alpha", "t_onset"}),
            jacobian=single_cell_jacobian,
            propose_starts=initial_guesses.single_cell_starts,
        ),
    )
}


def get_model(name: str) -> Model:
    """The registered model called ``name``; ``KeyError`` listing the known names otherwise."""
    try:
        return MODELS[name]
    except KeyError:
        raise KeyError(f"unknown model {name!r}; known models: {sorted(MODELS)}") from None


def propose_initial(
    model: Model,
    x: np.ndarray,
    y: np.ndarray,
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> list[dict[str, float]]:
    """Data-driven starting points for a fit, best guess first, each complete and inside bounds.

    The model's proposer supplies what it can from the data (plateau, span of the decline); the
    remaining parameters take their defaults. Values are clipped into the bounds.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    proposals = model.propose_starts(x, y) if model.propose_starts else [{}]
    starts = []
    for proposal in proposals or [{}]:
        start = {}
        for p in model.parameters:
            lower, upper = (bounds or {}).get(p.name, (p.lower, p.upper))
            value = float(proposal.get(p.name, p.default))
            start[p.name] = _inside(value, lower, upper)
        starts.append(start)
    return starts


def _inside(value: float, lower: float, upper: float) -> float:
    """``value`` clipped into ``[lower, upper]`` (the optimiser nudges it off a bound itself)."""
    return min(max(value, lower), upper)
