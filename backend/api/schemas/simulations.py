"""Pore-scale runs and sweeps: parameters (the paper's Table 3 as defaults), requests, outputs.

The parameter model is generated from :class:`worker.sph.config.SPHConfig`, so its defaults
are the solver's (Table 3, repaired) and a field added to the solver appears here; the table
below adds units, ranges and descriptions. Run-control fields the service decides itself
(threads, checkpoint and progress cadence) are not exposed.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)
from pydantic.json_schema import SkipJsonSchema

from backend.specs.simulations import (
    SimilarityGroups,
    SimilarityGroups3D,
    SPH3DParameters,
    SPHParameters,
    split_service_fields,
)
from backend.specs.text import Line, Text


class SimulationRequest(BaseModel):
    """A run given by its solver ``parameters`` (SI units) or by its dimensionless ``groups``."""

    model_config = ConfigDict(extra="forbid")

    name: Line = Field(default="", max_length=200, description="A name to tell the run apart")
    notes: Text = Field(default="", max_length=10_000, description="Free-text notes")
    parameters: SPHParameters = Field(default_factory=SPHParameters)  # type: ignore[valid-type]
    groups: SimilarityGroups | None = Field(
        default=None, description="Instead of parameters: the dimensionless groups")
    dimension: Literal[2, 3] = Field(
        default=2, description="2: the paper's 2-D model (parameters or groups); 3: a 3-D run "
        "on a sphere pack, given by parameters_3d or groups_3d")
    parameters_3d: SPH3DParameters | None = Field(  # type: ignore[valid-type]
        default=None, description="With dimension 3: the 3-D run's fields (defaults: a "
        "simple-cubic cell at solid fraction 0.125)")
    groups_3d: SimilarityGroups3D | None = Field(
        default=None, description="With dimension 3, instead of parameters_3d: a deposition "
        "run's dimensionless groups")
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
        if data.get("dimension", 2) == 3:
            if data.get("parameters") or data.get("groups") is not None:
                raise ValueError("dimension 3: give the run's fields in parameters_3d (or its "
                                 "groups in groups_3d), not parameters or groups")
            if data.get("groups_3d") is not None:
                if data.get("parameters_3d") is not None:
                    raise ValueError("give either parameters_3d or groups_3d, not both")
                if isinstance(data["groups_3d"], dict):
                    data["groups_3d"], ignored_groups = split_service_fields(data["groups_3d"])
                    data["ignored_fields"] = sorted(set(ignored) | set(ignored_groups))
                data["parameters_3d"] = None        # derived from the groups, below
            elif data.get("parameters_3d") is None:
                data["parameters_3d"] = {}
        elif data.get("parameters_3d") is not None or data.get("groups_3d") is not None:
            raise ValueError("parameters_3d and groups_3d need dimension 3")
        if data.get("groups") is not None and data.get("parameters"):
            raise ValueError("give either parameters or groups, not both")
        return data

    @model_validator(mode="after")
    def _parameters_from_groups(self) -> SimulationRequest:
        """The solver parameters of a run given by its groups (the groups are validated as
        fields first, so a bad group's error is located at it)."""
        if self.groups_3d is not None:
            self.parameters_3d = _derived(SPH3DParameters, self.groups_3d.parameters(),
                                          "groups_3d")
        if self.groups is not None:
            self.parameters = _derived(SPHParameters, self.groups.parameters(), "groups")
        return self

    @property
    def stored_groups(self) -> dict[str, Any] | None:
        """The groups the run was given by (2-D or 3-D), as stored with it."""
        groups = self.groups if self.groups is not None else self.groups_3d
        return groups.model_dump() if groups is not None else None

    @property
    def parameters_loc(self) -> tuple[str, str]:
        """Where this request's run fields are, for errors found after validation."""
        return ("body", "parameters_3d") if self.dimension == 3 else ("body", "parameters")

    def normalised(self) -> dict[str, Any]:
        if self.parameters_3d is not None:
            return self.parameters_3d.normalised()  # type: ignore[attr-defined]
        return self.parameters.normalised()  # type: ignore[attr-defined]


def _derived(model: Any, parameters: dict[str, Any], source: str) -> Any:
    """``parameters`` (derived from groups) validated by the solver parameters' ``model``: a
    refusal names the groups and the solver field they gave."""
    try:
        return model.model_validate(parameters)
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in first["loc"]) or "parameters"
        raise ValueError(f"{source}: these groups give the solver {where} = "
                         f"{first.get('input')!r}, refused: {first['msg']}") from None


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
    dimension: Literal[2, 3] = Field(description="2: the paper's 2-D model; 3: a sphere pack")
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


class GrainOut(BaseModel):
    x: float = Field(description="Centre x (m)")
    y: float = Field(description="Centre y (m)")
    radius: float = Field(description="Radius D / 2 (m)")


class PlateOut(BaseModel):
    y_low: float = Field(description="Lower edge (m); the plate spans 0 <= x < Lx")
    y_high: float = Field(description="Upper edge (m)")


class SphereOut(BaseModel):
    x: float = Field(description="Centre x (m)")
    y: float = Field(description="Centre y (m)")
    z: float = Field(description="Centre z (m)")
    radius: float = Field(description="Radius (m)")


class SolidOut(BaseModel):
    geometry: Literal["array", "channel", "pack"]
    grains: list[GrainOut] = Field(description="The grains of an array (empty for a channel)")
    plates: list[PlateOut] = Field(description="The solid band of a channel (empty for an array)")
    spheres: list[SphereOut] = Field(
        default_factory=list, description="3-D runs: the spheres of the pack (periodic cube)")


class SnapshotOut(BaseModel):
    index: int
    t: float
    t_dimensionless: float | None = Field(description="t U / S (None for runs made before it)")
    Lx: float
    Ly: float
    Lz: float | None = Field(default=None, description="3-D runs: the box's depth (m)")
    dx: float | None = Field(default=None, description="3-D runs: the lattice spacing (m)")
    dimension: Literal[2, 3] = Field(default=2, description="2 or 3 (3: the fields add z)")
    n_total: int
    n_returned: int
    solid: SolidOut | None = Field(
        description="The solid to draw under the particles, from the run's parameters (None "
        "when they no longer describe a geometry)")
    fields: dict[str, list[float]] = Field(
        description="Per-particle columns: x, y (and z in 3-D) (m), kind (0 fluid, 1 wall, "
        "2 deposit), c_ratio (C/C_in), speed (m/s), and vx, vy (vz) when asked for")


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
