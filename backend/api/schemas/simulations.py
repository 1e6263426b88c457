"""Pore-scale runs and sweeps: parameters (the paper's Table 3 as defaults), requests, outputs.

The parameter model is generated from :class:`worker.sph.config.SPHConfig`, so its defaults
are the solver's (Table 3, repaired) and a field added to the solver appears here; the table
below adds units, ranges and descriptions. Run-control fields the service decides itself
(threads, checkpoint and progress cadence) are not exposed.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from datetime import datetime
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    create_model,
    field_validator,
    model_validator,
)
from pydantic.json_schema import SkipJsonSchema

from backend.api.schemas.text import Line, Text
from worker.sph.config import (
    DENSITY_DIFFUSIONS,
    DRIVES,
    GEOMETRIES,
    INTEGRATORS,
    PAIR_VISCOSITIES,
    WALL_CONDITIONS,
    SPHConfig,
)
from worker.sph.similarity import SimilaritySpec

#: Set by the service, never by a request (a CLI file that sets them is accepted: they are
#: ignored with a warning, see :func:`split_service_fields`).
SERVICE_FIELDS = frozenset({"checkpoint_every", "chunk_steps", "threads"})
#: Snapshots taken when a request names none: this many, evenly spaced over [0, t_end].
DEFAULT_SNAPSHOTS = 11
MAX_SNAPSHOTS = 200
#: Smallest grain diameter / spacing of an array run (as the D_over_S group's range).
MIN_D_OVER_S = 0.05


@dataclass(frozen=True)
class ParameterSpec:
    unit: str
    description: str
    ge: float | None = None
    gt: float | None = None
    le: float | None = None


SPECS: dict[str, ParameterSpec] = {
    "geometry": ParameterSpec("", "array: periodic square array of grains; channel: plane gap"),
    "D": ParameterSpec("m", "grain diameter", gt=0, le=1e-2),
    "S": ParameterSpec("m", "grain centre spacing (> D)", gt=0, le=1e-2),
    "nx": ParameterSpec("", "grain cells along the flow", ge=1, le=64),
    "ny": ParameterSpec("", "grain cells across the flow", ge=1, le=64),
    "channel_width": ParameterSpec("m", "fluid gap between the plates (channel)", gt=0, le=1e-2),
    "channel_length": ParameterSpec("m", "periodic length along the flow (channel)", gt=0,
                                    le=1e-2),
    "dx": ParameterSpec("m", "particle spacing (adjusted to tile the cell)", gt=0, le=1e-3),
    "h_factor": ParameterSpec("dx", "kernel support radius h / dx", ge=1.5, le=4),
    "wall_depth_factor": ParameterSpec("h", "wall layers below the grain surface", ge=1, le=3),
    "rho0": ParameterSpec("kg/m3", "reference density", gt=0, le=1e5),
    "mu": ParameterSpec("Pa s", "dynamic viscosity", gt=0, le=10),
    "Dc": ParameterSpec("m2/s", "floc diffusivity", ge=0, le=1e-3),
    "g": ParameterSpec("m/s2", "body-force acceleration driving the flow along +x", gt=0,
                       le=1e3),
    "drive": ParameterSpec("", "force: constant body force g; rate: constant Darcy velocity "
                           "(U or Re), g adjusted during the run"),
    "U": ParameterSpec("m/s", "target superficial (Darcy) velocity (drive rate)", gt=0, le=10),
    "Re": ParameterSpec("", "target Reynolds number U D / nu, instead of U (drive rate)", gt=0,
                        le=100),
    "drive_response_time": ParameterSpec("s", "time constant of the rate controller (default: "
                                         "2 viscous relaxation times or 2 acoustic crossings)",
                                         gt=0),
    "g_max": ParameterSpec("m/s2", "largest force the rate drive applies (default: the "
                           "step's body-force limit)", gt=0),
    "deposit_pair_viscosity": ParameterSpec("", "viscosity of a fluid-deposit pair: harmonic "
                                            "(2 k / (1 + k) mu) or arithmetic ((1 + k) / 2 mu) mean"),
    "capture_time": ParameterSpec("s", "a floc meeting the capture conditions attaches at the "
                                  "rate 1 / capture_time (unset: at once)", gt=0),
    "capture_relax_time": ParameterSpec("s", "a new deposit's velocity ramps to zero over this "
                                        "time (default 10 h / c)", ge=0),
    "enclosed_share": ParameterSpec("", "fluid next to a deposit with less than this fluid "
                                    "share of its kernel joins it (0: off)", ge=0, le=0.49),
    "seal_pockets": ParameterSpec("", "fluid cut off from every flow path by deposits joins "
                                  "them"),
    "c": ParameterSpec("m/s", "artificial sound speed", gt=0, le=1e3),
    "Cr": ParameterSpec("", "Courant number of the acoustic time step", gt=0, le=1),
    "dt": ParameterSpec("s", "time step override (must not exceed the stability limits)", gt=0),
    "viscous_coefficient": ParameterSpec("", "viscous time-step coefficient", gt=0, le=0.25),
    "delta": ParameterSpec("", "delta-SPH density diffusion coefficient", ge=0, le=1),
    "shift_A": ParameterSpec("", "particle shifting coefficient (0: off)", ge=0, le=10),
    "volume_correction": ParameterSpec("", "keep the fluid volume at its initial value"),
    "C_in": ParameterSpec("any", "injected floc concentration", gt=0, le=1e6),
    "C_cr_ratio": ParameterSpec("C_in", "critical concentration C_cr / C_in", ge=0, le=1),
    "V_cr": ParameterSpec("m/s", "critical speed: slower flocs may deposit", ge=0, le=10),
    "capture_factor": ParameterSpec("h", "capture distance / h", gt=0, le=1),
    "deposit_viscosity_factor": ParameterSpec("mu", "deposit viscosity / mu", ge=1, le=1e4),
    "deposition": ParameterSpec("", "deposition rule on"),
    "deposition_every": ParameterSpec("steps", "apply the deposition rule every N steps", ge=1,
                                      le=1000),
    "reentrainment": ParameterSpec("", "release deposits under high shear"),
    "V_release": ParameterSpec("m/s", "release speed (default 2 V_cr)", ge=0, le=10),
    "release_exposure": ParameterSpec("", "minimum fluid share of a deposit's kernel sum to be "
                                      "released", ge=0, le=1),
    "deposit_min_age": ParameterSpec("s", "a deposit may be released only after this long "
                                     "(default h / V_release)", ge=0),
    "recapture_delay": ParameterSpec("s", "a released particle may deposit again only after "
                                     "this long (default h / V_release)", ge=0),
    "integrator": ParameterSpec("", "midpoint: second-order predictor-corrector; verlet: one "
                                "pass per step, first order in viscous transients"),
    "sort_every": ParameterSpec("steps", "steps between re-orderings of the particles by cell "
                                "(speed only; 0: never)", ge=0, le=1_000_000),
    "t_end": ParameterSpec("s", "simulated injection time (the ceiling in steady mode)", gt=0),
    "stop_when_steady": ParameterSpec("", "stop once K (and the deposit count) has levelled "
                                      "off over the trailing window; t_end is the ceiling"),
    "steady_tolerance": ParameterSpec("", "levelled: spread (max - min) / mean over the window "
                                      "at most this", gt=0, le=0.5),
    "steady_window": ParameterSpec("", "the trailing window, as a fraction of the run time so "
                                   "far", gt=0, le=0.5),
    "steady_min_time": ParameterSpec("s", "never stop before this injection time", ge=0),
    "spinup_time": ParameterSpec("s", "flow establishment before injection", ge=0),
    "inject": ParameterSpec("", "inflow concentration rule on"),
    "series_every": ParameterSpec("steps", "steps between time-series samples", ge=1, le=100000),
    "snapshot_times": ParameterSpec("s", f"injection times of particle snapshots (default "
                                    f"{DEFAULT_SNAPSHOTS} evenly over [0, t_end])"),
    "skin_factor": ParameterSpec("h", "neighbour-list skin / h", ge=0, le=1),
    "wall_condition": ParameterSpec("", "surface: no-slip and pressure condition on the grain "
                                    "surface to second order (local fits); paper: the "
                                    "paper's kernel-averaged extrapolation (11)"),
    "density_diffusion": ParameterSpec("", "antuono: delta-SPH with the density-gradient "
                                       "correction (no spurious mass source at walls); "
                                       "molteni: the uncorrected term"),
    "wall_extrapolation_cap": ParameterSpec("", "cap of the wall velocity extrapolation "
                                            "(wall_condition paper)", gt=0, le=100),
    "wall_iterations": ParameterSpec("", "sweeps of the wall pressure condition per stage",
                                     ge=1, le=20),
}


def _field_definitions() -> dict[str, Any]:
    hints = typing.get_type_hints(SPHConfig)
    defaults = SPHConfig()
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(SPHConfig):
        if f.name in SERVICE_FIELDS:
            continue
        spec = SPECS.get(f.name, ParameterSpec("", "see docs/sph.md"))
        annotation = hints[f.name]
        if f.name == "geometry":
            annotation = Literal[GEOMETRIES]  # type: ignore[valid-type]
        elif f.name == "integrator":
            annotation = Literal[INTEGRATORS]  # type: ignore[valid-type]
        elif f.name == "drive":
            annotation = Literal[DRIVES]  # type: ignore[valid-type]
        elif f.name == "deposit_pair_viscosity":
            annotation = Literal[PAIR_VISCOSITIES]  # type: ignore[valid-type]
        elif f.name == "wall_condition":
            annotation = Literal[WALL_CONDITIONS]  # type: ignore[valid-type]
        elif f.name == "density_diffusion":
            annotation = Literal[DENSITY_DIFFUSIONS]  # type: ignore[valid-type]
        elif f.name == "snapshot_times":
            annotation = list[float] | None
        default = None if f.name == "snapshot_times" else getattr(defaults, f.name)
        unit = f" [{spec.unit}]" if spec.unit else ""
        fields[f.name] = (annotation, Field(
            default=default, description=spec.description + unit, ge=spec.ge, gt=spec.gt,
            le=spec.le, json_schema_extra={"unit": spec.unit}))
    return fields


class _ParametersBase(BaseModel):
    model_config = ConfigDict(extra="forbid")

    @field_validator("snapshot_times", check_fields=False)
    @classmethod
    def _snapshot_times(cls, value: list[float] | None) -> list[float] | None:
        if value is None:
            return None
        if len(value) > MAX_SNAPSHOTS:
            raise ValueError(f"at most {MAX_SNAPSHOTS} snapshot times")
        if any(t < 0 for t in value):
            raise ValueError("snapshot times are injection times and must be >= 0")
        return sorted(set(value))

    @model_validator(mode="after")
    def _consistent(self) -> _ParametersBase:
        """The solver's own cross-field checks (D < S, a given dt within the stability
        limits, ...), then the snapshot range."""
        config = self.solver_config()
        config.validate()  # ValueError -> 422 naming the fields
        if config.geometry == "array" and not config.D >= MIN_D_OVER_S * config.S:
            raise ValueError(f"need D >= {MIN_D_OVER_S} S (a grain this small is not resolved; "
                             f"the D_over_S group's range), got D={config.D}, S={config.S}")
        try:
            config.time_step()  # a given dt must not exceed the stability limits
        except ArithmeticError as exc:  # e.g. mu / rho0 underflowing to a zero viscosity
            raise ValueError(f"the time step cannot be computed from mu, rho0, c, dx, h_factor "
                             f"and Cr ({exc or type(exc).__name__}): values too extreme for "
                             f"floating point") from None
        times = getattr(self, "snapshot_times")
        if times and times[-1] > self.t_end * (1 + 1e-12):  # type: ignore[attr-defined]
            raise ValueError(f"snapshot_times: {times[-1]} is after t_end = "
                             f"{self.t_end}")  # type: ignore[attr-defined]
        return self

    def normalised(self) -> dict[str, Any]:
        """Canonical parameters: defaults filled in, snapshot times made explicit."""
        data = self.model_dump()
        if not data["snapshot_times"]:
            t_end = data["t_end"]
            data["snapshot_times"] = [t_end * k / (DEFAULT_SNAPSHOTS - 1)
                                      for k in range(DEFAULT_SNAPSHOTS)]
        return data

    def solver_config(self, **service: Any) -> SPHConfig:
        data = self.model_dump()
        data["snapshot_times"] = data["snapshot_times"] or []
        return SPHConfig(**data, **service)


SPHParameters = create_model(  # type: ignore[call-overload]
    "SPHParameters", __base__=_ParametersBase,
    __doc__="Solver parameters, SI units; defaults are the paper's Table 3 (repaired).",
    **_field_definitions())


CHOICES = {"geometry": list(GEOMETRIES), "integrator": list(INTEGRATORS),
           "drive": list(DRIVES), "deposit_pair_viscosity": list(PAIR_VISCOSITIES),
           "wall_condition": list(WALL_CONDITIONS),
           "density_diffusion": list(DENSITY_DIFFUSIONS)}


def parameter_table() -> list[dict[str, Any]]:
    """Every parameter with its default, unit, range and description (for forms and docs)."""
    rows = []
    for name, info in SPHParameters.model_fields.items():
        spec = SPECS.get(name, ParameterSpec("", "see docs/sph.md"))
        rows.append({"name": name, "default": info.default, "unit": spec.unit,
                     "description": spec.description, "minimum": spec.ge if spec.ge is not None
                     else spec.gt, "exclusive_minimum": spec.gt is not None,
                     "maximum": spec.le, "type": _type_name(info.annotation),
                     "choices": CHOICES.get(name)})
    return rows


def _type_name(annotation: Any) -> str:
    text = str(annotation)
    for name in ("bool", "int", "float"):
        if annotation is getattr(__builtins__, name, None) or text == f"<class '{name}'>":
            return name
    if "list" in text:
        return "list[float]"
    if "float" in text:
        return "float | null"
    return "string"


#: Ranges and descriptions of the groups; defaults come from SimilaritySpec (one source).
GROUP_SPECS: dict[str, ParameterSpec] = {
    "Re": ParameterSpec("", "U D / nu", gt=0, le=10),
    "Pe": ParameterSpec("", "U D / Dc", gt=0, le=1e7),
    "V_cr_over_U": ParameterSpec("", "critical capture speed / U", gt=0, le=1e3),
    "C_cr_ratio": ParameterSpec("", "C_cr / C_in", ge=0, le=1),
    "capture_over_h": ParameterSpec("", "capture distance / h", gt=0, le=1),
    "deposit_viscosity_ratio": ParameterSpec("", "deposit mu / mu", ge=1, le=1e4),
    "D_over_S": ParameterSpec("", "grain diameter / spacing", ge=0.05, le=0.99),
    "S_over_dx": ParameterSpec("", "resolution: spacings per cell", ge=12, le=400),
    "V_release_over_V_cr": ParameterSpec("", "release speed / V_cr", ge=1, le=100),
    "capture_time": ParameterSpec("S/U", "attachment time of a qualifying floc", gt=0, le=1e3),
    "Ma_max": ParameterSpec("", "Mach number at the fastest throat speed", gt=0, le=0.3),
    "density_variation_max": ParameterSpec("", "target max |rho/rho0 - 1|", gt=0, le=0.1),
    "K_ratio_floor": ParameterSpec("", "the rate is held down to this K/K_init (sizes c)",
                                   ge=1e-3, le=1),
    "t_end": ParameterSpec("S/U", "injection time", gt=0, le=1e4),
    "spinup": ParameterSpec("S/U", "flow establishment before injection", ge=0, le=1e3),
    "snapshot_times": ParameterSpec("S/U", "snapshot times"),
    "S": ParameterSpec("m", "grain spacing (sets the scale only)", gt=0, le=1e-2),
    "mu": ParameterSpec("Pa s", "viscosity (sets the scale only)", gt=0, le=10),
    "rho0": ParameterSpec("kg/m3", "density (sets the scale only)", gt=0, le=1e5),
}
#: SPHConfig fields a groups request may also set (run layout and output).
GROUP_PASS_THROUGH = {"nx": (int, 4, ParameterSpec("", "grain cells along the flow", ge=1, le=64)),
                      "ny": (int, 1, ParameterSpec("", "grain cells across the flow", ge=1, le=64)),
                      "reentrainment": (bool, True, ParameterSpec("", "release under shear")),
                      "series_every": (int, 20, ParameterSpec("steps", "steps between samples",
                                                              ge=1, le=100_000)),
                      **{name: (kind, getattr(SPHConfig(), name), SPECS[name])
                         for name, kind in (("deposition_every", int), ("stop_when_steady", bool),
                                            ("steady_tolerance", float),
                                            ("steady_window", float))}}


def _group_fields() -> dict[str, Any]:
    defaults = SimilaritySpec()
    hints = typing.get_type_hints(SimilaritySpec)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(SimilaritySpec):
        if f.name == "extra":
            continue
        spec = GROUP_SPECS[f.name]
        unit = f" [{spec.unit}]" if spec.unit else ""
        default = getattr(defaults, f.name)
        if f.name == "snapshot_times":
            fields[f.name] = (list[float], Field(default_factory=list, max_length=MAX_SNAPSHOTS,
                                                 description=spec.description + unit))
            continue
        fields[f.name] = (hints[f.name], Field(default=default, description=spec.description + unit,
                                               ge=spec.ge, gt=spec.gt, le=spec.le))
    for name, (kind, default, spec) in GROUP_PASS_THROUGH.items():
        fields[name] = (kind, Field(default=default, description=spec.description,
                                    ge=spec.ge, gt=spec.gt, le=spec.le))
    return fields


class _GroupsBase(BaseModel):
    """A deposition run by its dimensionless groups (:class:`worker.sph.similarity.SimilaritySpec`,
    whose defaults these are); the service chooses the dimensional values (U from Re, c from the
    Mach and density limits). Times are in units of S / U."""

    model_config = ConfigDict(extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _cli_keys(cls, data: Any) -> Any:
        """A CLI file's run-control keys are the service's to decide: dropped here."""
        if isinstance(data, dict):
            return {k: v for k, v in data.items() if k not in SERVICE_FIELDS}
        return data

    def spec(self) -> SimilaritySpec:
        data = self.model_dump()
        extra = {k: data.pop(k) for k in GROUP_PASS_THROUGH}
        return SimilaritySpec(**data, extra=extra)

    def parameters(self) -> dict[str, Any]:
        """The dimensional solver parameters these groups give (service fields removed)."""
        try:
            cfg = self.spec().to_config()
        except (ValueError, ArithmeticError) as exc:   # extreme groups overflow or vanish
            raise ValueError(f"groups: {exc or type(exc).__name__}") from None
        out = cfg.to_dict()
        for k in SERVICE_FIELDS:
            out.pop(k, None)
        return out


SimilarityGroups = create_model(  # type: ignore[call-overload]
    "SimilarityGroups", __base__=_GroupsBase, __doc__=_GroupsBase.__doc__, **_group_fields())


def split_service_fields(parameters: Any) -> tuple[Any, list[str]]:
    """Remove the service's own fields from a parameter mapping (a CLI file may set them)."""
    if not isinstance(parameters, dict):
        return parameters, []
    ignored = sorted(k for k in parameters if k in SERVICE_FIELDS)
    return {k: v for k, v in parameters.items() if k not in SERVICE_FIELDS}, ignored


class SimulationRequest(BaseModel):
    """A run given by its solver ``parameters`` (SI units) or by its dimensionless ``groups``."""

    model_config = ConfigDict(extra="forbid")

    name: Line = Field(default="", max_length=200, description="A name to tell the run apart")
    notes: Text = Field(default="", max_length=10_000, description="Free-text notes")
    parameters: SPHParameters = Field(default_factory=SPHParameters)  # type: ignore[valid-type]
    groups: SimilarityGroups | None = Field(
        default=None, description="Instead of parameters: the dimensionless groups")
    new_run: bool = Field(
        default=False, description="Start a new run even if one with identical parameters exists")
    # set by the validator below, never by the client (and not in the API document)
    ignored_fields: SkipJsonSchema[list[str]] = Field(default_factory=list)

    @model_validator(mode="before")
    @classmethod
    def _cli_keys_and_groups(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        data = dict(data)
        data["parameters"], ignored = split_service_fields(data.get("parameters", {}))
        if isinstance(data.get("groups"), dict):
            data["groups"], ignored_groups = split_service_fields(data["groups"])
            ignored = sorted(set(ignored) | set(ignored_groups))
        data["ignored_fields"] = ignored
        if data.get("groups") is not None:
            if data.get("parameters"):
                raise ValueError("give either parameters or groups, not both")
            groups = SimilarityGroups.model_validate(data["groups"])
            data["groups"] = groups
            data["parameters"] = groups.parameters()
            try:
                SPHParameters.model_validate(data["parameters"])
            except ValidationError as exc:
                first = exc.errors(include_url=False)[0]
                where = ".".join(str(p) for p in first["loc"]) or "parameters"
                raise ValueError(f"groups: these groups give the solver {where} = "
                                 f"{first.get('input')!r}, refused: {first['msg']}") from None
        return data

    def normalised(self) -> dict[str, Any]:
        return self.parameters.normalised()  # type: ignore[attr-defined]


class RerunRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    changes: dict[str, Any] = Field(
        default_factory=dict, description="Parameters to change from the parent run's")


class SweepRequest(BaseModel):
    """A grid of runs over one or two solver parameters (``base``), or over one or two
    dimensionless groups (``base_groups``; e.g. the design chart over ``V_cr_over_U`` and
    ``C_cr_ratio``)."""

    model_config = ConfigDict(extra="forbid")

    name: Line = Field(default="", max_length=200)
    base: SPHParameters = Field(default_factory=SPHParameters)  # type: ignore[valid-type]
    base_groups: SimilarityGroups | None = Field(
        default=None, description="Instead of base: the groups every point starts from")
    vary: dict[str, list[float]] = Field(
        description="One or two parameters (or groups), each with the list of values to run",
        min_length=1, max_length=2)


class Estimate(BaseModel):
    n_particles: int
    n_fluid: int
    n_steps: int
    dt_s: float
    particle_steps: float
    throughput_particle_steps_per_s: float
    throughput_source: str
    expected_minutes: float
    dimensionless_groups: dict[str, float | None]
    warnings: list[str]


class EstimateOut(BaseModel):
    parameters: dict[str, Any]
    estimate: Estimate
    ignored_fields: list[str] = Field(default_factory=list)


class SimulationOut(BaseModel):
    id: int
    name: str
    notes: str
    groups: dict[str, Any] | None = Field(
        description="The dimensionless groups the run was specified by, if it was")
    status: str
    progress: float
    progress_message: str
    error: str | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    heartbeat_at: datetime | None
    steps_done: int
    n_steps: int
    n_particles: int
    simulated_time_s: float | None
    t_end_s: float
    particle_steps_per_s: float | None
    eta_s: float | None
    estimate: dict[str, Any]
    dimensionless_groups: dict[str, float | None]
    warnings: list[str]
    parameters: dict[str, Any]
    summary: dict[str, Any] | None = Field(
        description="The solver's summary once the run has ended (K_init, K_final, deposits, "
        "wall time, measured dimensionless groups...)")
    cell_fit_status: Literal["pending", "ok", "failed"] = Field(
        description="Whether /cell-fit has a fit (it is made when the run finishes)")
    cell_fit_message: str | None = Field(description="Why there is no cell fit, if there is none")
    provenance: dict[str, Any] | None
    parent_id: int | None
    sweep_id: int | None
    sweep_point: dict[str, float] | None
    deliveries: int
    resumed_from_steps: list[int]
    checkpoint_step: int | None
    cancel_requested: bool
    owner_id: int | None
    job_id: int
    job_url: str
    links: dict[str, str]


class SimulationAccepted(BaseModel):
    simulation: SimulationOut
    simulation_url: str
    existing: bool = Field(description="True when an identical earlier run was returned")
    ignored_fields: list[str] = Field(
        default_factory=list, description="CLI-only keys of the request that were ignored")


class SnapshotInfo(BaseModel):
    index: int
    t: float
    n_particles: int
    deposits: int
    url: str


class SnapshotOut(BaseModel):
    index: int
    t: float
    t_dimensionless: float | None = Field(description="t U / S (None for runs made before it)")
    Lx: float
    Ly: float
    n_total: int
    n_returned: int
    fields: dict[str, list[float]] = Field(
        description="Per-particle columns: x, y (m), kind (0 fluid, 1 wall, 2 deposit), "
        "c_ratio (C/C_in), speed (m/s), and vx, vy when asked for")


class CellFitOut(BaseModel):
    simulation_id: int
    k_fin_over_k_init: dict[str, float | None]
    tau_s: dict[str, float | None]
    t_onset_s: dict[str, float | None]
    time_scale_s: float | None = Field(description="S / U: the unit of the dimensionless times")
    tau_dimensionless: dict[str, float | None] = Field(description="tau U / S, with interval")
    t_onset_dimensionless: dict[str, float | None]
    report: dict[str, Any]


class PredictionOut(BaseModel):
    simulation_id: int
    experiment_id: int
    T_mode: Literal["fixed", "fit"]
    T_s: float
    T_ci95: list[float | None] | None
    k_fin_over_k_init: float
    tau_s: float
    alpha: float
    rmse: float
    measured: dict[str, list[float]]
    predicted: dict[str, list[float]]


class SweepPoint(BaseModel):
    values: dict[str, float]
    simulation_id: int
    status: str
    progress: float
    k_fin_over_k_init: float | None
    tau_s: float | None
    tau_dimensionless: float | None = Field(description="tau U / S")
    groups: dict[str, float | None] = Field(
        description="The run's dimensionless groups (V_cr_over_U, C_cr_ratio, Re, ...)")


class SweepOut(BaseModel):
    id: int
    name: str
    by_groups: bool = Field(description="True when the varied names are dimensionless groups")
    varied: dict[str, list[float]]
    n_points: int
    created_at: datetime
    owner_id: int | None
    status_counts: dict[str, int]
    points: list[SweepPoint]
