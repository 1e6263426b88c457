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

from worker.models import civan, initial_guesses
from worker.models.cells_in_series import cells_in_series
from worker.models.conditions import Conditions
from worker.models.filtration import deep_bed_filtration, wang_civan
from worker.models.single_cell import single_cell, single_cell_jacobian
from worker.models.slim_tube import long_tube, long_tube_jacobian, slim_tube, slim_tube_jacobian

ModelFunction = Callable[..., np.ndarray]
# Returns (values, {parameter name: d values / d parameter}) for every parameter of the model.
JacobianFunction = Callable[..., tuple[np.ndarray, dict[str, np.ndarray]]]
# Proposes starting points (first = best guess) from the data; may leave parameters out.
# Called as propose_starts(x, y), or for a model that uses conditions as
# propose_starts(x, y, conditions=..., x_unit=..., [fixed c_in, k_p it accepts]).
StartProposer = Callable[..., list[dict[str, float]]]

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
    # Physical unit when not tied to x (e.g. "1/m", "m/s"); None: dimensionless ("1").
    unit: str | None = None
    # A rate in the inverse unit of x ("1/s" or "1/PV"), e.g. Civan's C.
    inverse_time_like: bool = False
    # An integer setting (e.g. n_cells): may be fixed, never fitted.
    integer: bool = False

    def unit_for(self, x_unit: str) -> str:
        """The unit this parameter is reported in when x is in ``x_unit``."""
        if self.unit_time_like:
            return x_unit
        if self.inverse_time_like:
            return f"1/{x_unit}"
        return self.unit or "1"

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
    # Conditions (fields of worker.models.conditions.Conditions) the model always needs, and
    # those it needs in addition when x is time in seconds (to map x onto pore volumes).
    # A model with any of them is called as function(x, conditions=..., x_unit=..., **params),
    # and its start proposer as propose_starts(x, y, conditions=..., x_unit=...).
    required_conditions: tuple[str, ...] = ()
    required_conditions_time: tuple[str, ...] = ()
    description: str = ""
    # How fit_model(interval_method="auto") computes its 95 % intervals: "wald" (linearised at
    # the optimum) or "profile" (profile likelihood, for strongly nonlinear models).
    interval_method: str = "wald"

    def __post_init__(self) -> None:
        unknown = self.fixed_by_default - set(self.parameter_names)
        if unknown:
            raise ValueError(f"model {self.name}: fixed_by_default names unknown {sorted(unknown)}")
        known = set(Conditions.__dataclass_fields__)
        bad = set(self.required_conditions + self.required_conditions_time) - known
        if bad:
            raise ValueError(f"model {self.name}: unknown conditions {sorted(bad)}")
        if self.interval_method not in ("wald", "profile"):
            raise ValueError(f"model {self.name}: interval_method must be 'wald' or 'profile'")

    @property
    def uses_conditions(self) -> bool:
        """Whether the model function takes ``conditions`` and ``x_unit``."""
        return bool(self.required_conditions or self.required_conditions_time)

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

_N_CELLS = Parameter(
    "n_cells", False, 100.0, 1.0, 1e6, "number of equal cells in series (16); an integer",
    integer=True,
)
# Civan power law with a first-order deposit history (worker/models/civan.py).
_THETA_INF = Parameter(
    "theta_inf", False, 0.3, 1e-6, 0.999,
    "plateau fraction of the initial pore space filled by deposit (phi/phi0 -> 1 - theta_inf)",
)
_T_DEP = Parameter(
    "t_dep", True, 1.0, POSITIVE_FLOOR, math.inf,
    "time constant of the first-order deposit history (initial rate theta_inf / t_dep)",
)
_N_POWER = Parameter(
    "n", False, 3.0, 0.5, 10.0, "porosity-permeability exponent, K/K0 = (phi/phi0)^n (about 3)")
_RATE = Parameter(
    "rate", False, 0.1, POSITIVE_FLOOR, math.inf, "Civan's rate constant C (1/x unit)",
    inverse_time_like=True,
)
# Deep-bed filtration and Wang-Civan (worker/models/filtration.py).
_LAM = Parameter("lam", False, 10.0, 0.0, 1e6, "filtration coefficient lambda", unit="1/m")
_C_IN_FREE = Parameter(
    "c_in", False, 0.01, 1e-9, 0.5,
    "volume fraction of depositing asphaltene in the injected fluid",
)
_C_IN_WC = Parameter(
    "c_in", False, 0.05, 1e-9, 0.5,
    "volume fraction of depositing asphaltene in the injected fluid (fixed by default: it "
    "trades off against alpha and gamma)",
)
_WC_ALPHA = Parameter(
    "alpha", False, 1e-4, 0.0, 1e3, "surface deposition rate coefficient", unit="1/s")
_WC_BETA = Parameter(
    "beta", False, 1e3, 0.0, 1e9, "entrainment coefficient", unit="1/m")
_WC_V_CR = Parameter(
    "v_cr", False, 1e-4, 0.0, 10.0, "critical interstitial velocity for entrainment", unit="m/s")
_WC_GAMMA = Parameter(
    "gamma", False, 0.1, 0.0, 1e6, "pore-throat plugging coefficient", unit="1/m")
_WC_SNOWBALL = Parameter(
    "sigma_sb", False, 0.0, 0.0, 1e4,
    "snowball coefficient: plugging rate times (1 + sigma_sb E_p/phi0)",
)
_WC_K_P = Parameter(
    "k_p", False, 500.0, 0.0, 1e5, "plugging factor f_p = exp(-k_p E_p/phi0)")
_WC_SURFACE = Parameter(
    "surface_entrainment", False, 0.0, 0.0, 1.0,
    "entrainment of surface deposits relative to throat plugs (0: sticky, 1: alike)",
)
_PDE_CONDITIONS = ("length_m", "porosity")
_PDE_TIME_CONDITIONS = ("rate_m3_s", "pore_volume_m3")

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
        Model(
            name="cells_in_series",
            title="Cells in series, direct sum (16)",
            function=cells_in_series,
            parameters=(_K_FIN, _TAU, _T, _N_CELLS, _ALPHA, _T_ONSET),
            fixed_by_default=frozenset({"n_cells", "alpha", "t_onset"}),
            propose_starts=initial_guesses.slim_tube_starts,
        ),
        Model(
            name="civan_power_law",
            title="Civan power law, first-order deposit history",
            function=civan.civan_power_law,
            parameters=(_THETA_INF, _T_DEP, _N_POWER, _T_ONSET),
            fixed_by_default=frozenset({"n", "t_onset"}),
            jacobian=civan.civan_power_law_jacobian,
            propose_starts=initial_guesses.civan_power_law_starts,
        ),
        Model(
            name="gradual_pore_blocking",
            title="Civan diagnostic: gradual pore blocking, (K/K0)^(1/2) = 1 - C t",
            function=civan.gradual_pore_blocking,
            parameters=(_RATE, _T_ONSET),
            fixed_by_default=frozenset({"t_onset"}),
            jacobian=civan.gradual_pore_blocking_jacobian,
            propose_starts=initial_guesses.diagnostic_starts(lambda y: 1.0 - np.sqrt(y)),
        ),
        Model(
            name="single_pore_blocking",
            title="Civan diagnostic: single pore blocking, K/K0 = 1 - C t",
            function=civan.single_pore_blocking,
            parameters=(_RATE, _T_ONSET),
            fixed_by_default=frozenset({"t_onset"}),
            jacobian=civan.single_pore_blocking_jacobian,
            propose_starts=initial_guesses.diagnostic_starts(lambda y: 1.0 - y),
        ),
        Model(
            name="cake_filtration",
            title="Civan diagnostic: cake filtration, K0/K = 1 + C t",
            function=civan.cake_filtration,
            parameters=(_RATE, _T_ONSET),
            fixed_by_default=frozenset({"t_onset"}),
            jacobian=civan.cake_filtration_jacobian,
            propose_starts=initial_guesses.diagnostic_starts(lambda y: 1.0 / y - 1.0),
        ),
        Model(
            name="deep_bed_filtration",
            title="Deep-bed filtration along the tube",
            function=deep_bed_filtration,
            parameters=(_LAM, _C_IN_FREE, _N_POWER, _T_ONSET),
            fixed_by_default=frozenset({"n", "t_onset"}),
            propose_starts=initial_guesses.deep_bed_starts,
            required_conditions=_PDE_CONDITIONS,
            required_conditions_time=_PDE_TIME_CONDITIONS,
            interval_method="profile",
        ),
        Model(
            name="wang_civan",
            title="Wang and Civan (2001): deposition, entrainment, plugging along the tube",
            function=wang_civan,
            parameters=(_WC_ALPHA, _WC_BETA, _WC_V_CR, _WC_GAMMA, _C_IN_WC, _WC_SNOWBALL,
                        _WC_K_P, _WC_SURFACE, _T_ONSET),
            fixed_by_default=frozenset(
                {"c_in", "sigma_sb", "k_p", "surface_entrainment", "t_onset"}),
            propose_starts=initial_guesses.wang_civan_starts,
            required_conditions=_PDE_CONDITIONS + ("area_m2", "rate_m3_s"),
            required_conditions_time=("pore_volume_m3",),
            interval_method="profile",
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
    *,
    conditions=None,
    x_unit: str = "s",
    fixed: Mapping[str, float] | None = None,
) -> list[dict[str, float]]:
    """Data-driven starting points for a fit, best guess first, each complete and inside bounds.

    The model's proposer supplies what it can from the data (plateau, span of the decline); the
    remaining parameters take their defaults. Values are clipped into the bounds. Models that
    use conditions get them (and ``x_unit``) in their proposer, and the fixed values that shape
    the starts (``c_in``, ``k_p`` of Wang-Civan) when the proposer takes them.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    proposals: list[dict[str, float]]
    if not model.propose_starts:
        proposals = [{}]
    elif model.uses_conditions:
        import inspect

        accepted = inspect.signature(model.propose_starts).parameters
        extra = {k: float(v) for k, v in (fixed or {}).items() if k in accepted}
        try:
            proposals = model.propose_starts(x, y, conditions=conditions, x_unit=x_unit, **extra)
        except (ValueError, ArithmeticError):
            proposals = [{}]
    else:
        proposals = model.propose_starts(x, y)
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


def missing_conditions(model: Model | str, conditions: Conditions | dict | None,
                       x_unit: str | None = None) -> list[str]:
    """Names of the conditions ``model`` needs that ``conditions`` lacks (empty: all there).

    ``model`` is a :class:`~worker.models.registry.Model` or a registered name. With ``x_unit``
    "s" (or ``None``, the strict reading: either unit may be used) the fields a model needs to map
    seconds onto its internal pore-volume clock are required as well.
    """
    if not isinstance(model, Model):
        model = get_model(model)
    if conditions is None:
        conditions = Conditions()
    elif not isinstance(conditions, Conditions):
        conditions = Conditions.from_mapping(conditions)
    needed = list(model.required_conditions)
    if x_unit != "PV":
        needed += [n for n in model.required_conditions_time if n not in needed]
    return [name for name in needed if not conditions.has(name)]
