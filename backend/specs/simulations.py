"""Pore-scale run parameters as a job specifies them: the solver's parameters and the
dimensionless groups, validated (shared by the API, which accepts them, and by calibrations,
which turn groups into runs).

The parameter model is generated from :class:`worker.sph.config.SPHConfig`, so its defaults
are the solver's (Table 3, repaired) and a field added to the solver appears here; units,
ranges and descriptions come from :mod:`worker.sph.parameters`. Run-control fields the
service decides itself (threads, checkpoint and progress cadence) are not exposed.
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model, field_validator, model_validator

from backend.geometry_3d import geometry_3d
from worker.sph.config import SPHConfig
from worker.sph.parameters import CHOICES, DEFAULT_SNAPSHOTS, GROUPS, PARAMETERS
from worker.sph.parameters3d import CHOICES_3D, GROUPS_3D, PARAMETERS_3D
from worker.sph.similarity import SimilaritySpec
from worker.sph.similarity3d import GEOMETRIES as GROUP_GEOMETRIES_3D
from worker.sph.similarity3d import SimilaritySpec3D
from worker.sph.simulation3d import resolve_parameters_3d
from worker.sph.solver3d import Config3D

#: Set by the service, never by a request (a CLI file that sets them is accepted: they are
#: ignored with a warning, see :func:`split_service_fields`).
SERVICE_FIELDS = frozenset({"checkpoint_every", "chunk_steps", "threads"})
MAX_SNAPSHOTS = 200
#: Smallest grain diameter / spacing of an array run (as the D_over_S group's range).
MIN_D_OVER_S = 0.05


def _field_definitions() -> dict[str, Any]:
    hints = typing.get_type_hints(SPHConfig)
    defaults = SPHConfig()
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(SPHConfig):
        if f.name in SERVICE_FIELDS:
            continue
        spec = PARAMETERS[f.name]
        annotation = hints[f.name]
        if f.name in CHOICES:
            annotation = Literal[tuple(CHOICES[f.name])]  # type: ignore[valid-type]
        elif f.name == "snapshot_times":
            annotation = list[float] | None
        default = None if f.name == "snapshot_times" else getattr(defaults, f.name)
        unit = f" [{spec.unit}]" if spec.unit else ""
        fields[f.name] = (annotation, Field(
            default=default, description=spec.description + unit, ge=spec.ge, gt=spec.gt,
            le=spec.le, json_schema_extra={"unit": spec.unit}))
    return fields


def checked_snapshot_times(value: list[float] | None) -> list[float] | None:
    """Snapshot times sorted and deduplicated; at most MAX_SNAPSHOTS, none negative."""
    if value is None:
        return None
    if len(value) > MAX_SNAPSHOTS:
        raise ValueError(f"at most {MAX_SNAPSHOTS} snapshot times")
    if any(t < 0 for t in value):
        raise ValueError("snapshot times are injection times and must be >= 0")
    return sorted(set(value))


class _ParametersBase(BaseModel):
    model_config = ConfigDict(extra="forbid")

    @field_validator("snapshot_times", check_fields=False)
    @classmethod
    def _snapshot_times(cls, value: list[float] | None) -> list[float] | None:
        return checked_snapshot_times(value)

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


#: Fields of a 3-D request that may be left unset: the sizing rule (worker/sph/run3d.py)
#: and the geometry's wall cap (simulation3d.resolve_parameters_3d) fill them.
SIZED_3D = ("g", "t_end", "wall_extrapolation_cap")


def _field_definitions_3d() -> dict[str, Any]:
    hints = typing.get_type_hints(Config3D)
    defaults = Config3D()
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(Config3D):
        spec = PARAMETERS_3D[f.name]
        annotation = hints[f.name]
        default = getattr(defaults, f.name)
        if f.name in CHOICES_3D:
            annotation = Literal[tuple(CHOICES_3D[f.name])]  # type: ignore[valid-type]
        elif f.name in SIZED_3D:
            annotation, default = float | None, None
        unit = f" [{spec.unit}]" if spec.unit else ""
        fields[f.name] = (annotation, Field(
            default=default, description=spec.description + unit, ge=spec.ge, gt=spec.gt,
            le=spec.le, json_schema_extra={"unit": spec.unit}))
    spec = PARAMETERS_3D["snapshot_times"]
    fields["snapshot_times"] = (list[float] | None, Field(
        default=None, description=spec.description + f" [{spec.unit}]",
        json_schema_extra={"unit": spec.unit}))
    return fields


class _Parameters3DBase(BaseModel):
    """A 3-D run's fields, checked by the solver's own rules and resolved (``g`` and
    ``t_end`` sized when unset, the snapshot times spread) into what the run does."""

    model_config = ConfigDict(extra="forbid")

    @field_validator("snapshot_times", check_fields=False)
    @classmethod
    def _snapshot_times(cls, value: list[float] | None) -> list[float] | None:
        return checked_snapshot_times(value)

    @model_validator(mode="after")
    def _consistent(self) -> _Parameters3DBase:
        resolved = self.normalised()   # ValueError (naming the field) -> 422
        times = resolved["snapshot_times"]
        if times and times[-1] > resolved["t_end"] * (1 + 1e-12):
            raise ValueError(f"snapshot_times: {times[-1]} is after t_end = "
                             f"{resolved['t_end']}")
        return self

    def normalised(self) -> dict[str, Any]:
        """Canonical parameters: ``dimension = 3``, every field explicit."""
        try:
            return resolve_parameters_3d(self.model_dump(), build=geometry_3d)
        except ArithmeticError as exc:
            raise ValueError(f"these 3-D parameters cannot be sized: "
                             f"{exc or type(exc).__name__}") from None


SPH3DParameters = create_model(  # type: ignore[call-overload]
    "SPH3DParameters", __base__=_Parameters3DBase,
    __doc__="3-D run fields, SI units (worker/sph/solver3d.py Config3D); g and t_end left "
            "unset are sized by the documented rule.",
    **_field_definitions_3d())


def parameter_table(dimension: int = 2) -> list[dict[str, Any]]:
    """Every parameter with its default, unit, range and description (for forms and docs);
    ``dimension = 3``: the 3-D run's."""
    model, table, choices = ((SPH3DParameters, PARAMETERS_3D, CHOICES_3D) if dimension == 3
                             else (SPHParameters, PARAMETERS, CHOICES))
    rows = []
    for name, info in model.model_fields.items():
        spec = table[name]
        rows.append({"name": name, "default": info.default, "unit": spec.unit,
                     "description": spec.description, "minimum": spec.ge if spec.ge is not None
                     else spec.gt, "exclusive_minimum": spec.gt is not None,
                     "maximum": spec.le, "type": _type_name(info.annotation),
                     "choices": choices.get(name)})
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
    if "int" in text:
        return "int | null"
    return "string"


#: SPHConfig fields a groups request may also set (run layout and output), with their
#: defaults for runs by groups (the descriptions and ranges are the solver's).
GROUP_PASS_THROUGH = {name: (kind, default, PARAMETERS[name]) for name, kind, default in (
    ("nx", int, 4), ("ny", int, 1), ("reentrainment", bool, True), ("series_every", int, 20),
    ("deposition_every", int, SPHConfig().deposition_every),
    ("stop_when_steady", bool, SPHConfig().stop_when_steady),
    ("steady_tolerance", float, SPHConfig().steady_tolerance),
    ("steady_window", float, SPHConfig().steady_window))}


def _group_fields(spec_class: type, table: dict[str, Any], pass_through: dict[str, Any],
                  choices: dict[str, tuple[str, ...]] | None = None) -> dict[str, Any]:
    """Pydantic fields of a groups request: the spec dataclass's fields (defaults from it,
    units, ranges and descriptions from ``table``) and the run-control ``pass_through``."""
    defaults = spec_class()
    hints = typing.get_type_hints(spec_class)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(spec_class):
        if f.name == "extra":
            continue
        spec = table[f.name]
        unit = f" [{spec.unit}]" if spec.unit else ""
        if f.name == "snapshot_times":
            fields[f.name] = (list[float], Field(default_factory=list, max_length=MAX_SNAPSHOTS,
                                                 description=spec.description + unit))
            continue
        annotation = hints[f.name]
        if choices and f.name in choices:
            annotation = Literal[choices[f.name]]  # type: ignore[valid-type]
        fields[f.name] = (annotation, Field(default=getattr(defaults, f.name),
                                            description=spec.description + unit,
                                            ge=spec.ge, gt=spec.gt, le=spec.le))
    for name, (kind, default, spec) in pass_through.items():
        fields[name] = (kind, Field(default=default, description=spec.description,
                                    ge=spec.ge, gt=spec.gt, le=spec.le))
    return fields


class _GroupsCommon(BaseModel):
    """What a 2-D and a 3-D groups request share: no unknown keys, the CLI's run-control keys
    dropped."""

    model_config = ConfigDict(extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _cli_keys(cls, data: Any) -> Any:
        """A CLI file's run-control keys are the service's to decide: dropped here."""
        if isinstance(data, dict):
            return {k: v for k, v in data.items() if k not in SERVICE_FIELDS}
        return data


class _GroupsBase(_GroupsCommon):
    """A deposition run by its dimensionless groups (:class:`worker.sph.similarity.SimilaritySpec`,
    whose defaults these are); the service chooses the dimensional values (U from Re, c from the
    Mach and density limits). Times are in units of S / U."""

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
    "SimilarityGroups", __base__=_GroupsBase, __doc__=_GroupsBase.__doc__,
    **_group_fields(SimilaritySpec, GROUPS, GROUP_PASS_THROUGH))


#: Config3D fields a 3-D groups request may also set (run control), with their defaults for
#: runs by groups (the descriptions and ranges are the 3-D solver's).
GROUP_PASS_THROUGH_3D = {name: (kind, default, PARAMETERS_3D[name]) for name, kind, default in (
    ("reentrainment", bool, True), ("sample_every", int, 50),
    ("deposition_every", int, Config3D().deposition_every),
    ("stop_when_steady", bool, False),
    ("steady_tolerance", float, Config3D().steady_tolerance),
    ("steady_window", float, Config3D().steady_window))}


class _Groups3DBase(_GroupsCommon):
    """A 3-D deposition run by its dimensionless groups
    (:class:`worker.sph.similarity3d.SimilaritySpec3D`, whose defaults these are); the service
    chooses the dimensional values (U from Re, c from the Mach and density limits). Times are
    in units of L / U (L the cube side)."""

    @model_validator(mode="after")
    def _consistent(self) -> _Groups3DBase:
        self.spec().validate()      # ValueError naming the group -> 422
        return self

    def spec(self) -> SimilaritySpec3D:
        data = self.model_dump()
        extra = {k: data.pop(k) for k in GROUP_PASS_THROUGH_3D}
        return SimilaritySpec3D(**data, extra=extra)

    def parameters(self) -> dict[str, Any]:
        """The 3-D solver fields these groups give."""
        try:
            return self.spec().parameters()
        except (ValueError, ArithmeticError) as exc:   # extreme groups overflow or vanish
            raise ValueError(f"groups_3d: {exc or type(exc).__name__}") from None


SimilarityGroups3D = create_model(  # type: ignore[call-overload]
    "SimilarityGroups3D", __base__=_Groups3DBase, __doc__=_Groups3DBase.__doc__,
    **_group_fields(SimilaritySpec3D, GROUPS_3D, GROUP_PASS_THROUGH_3D,
                    {"geometry": GROUP_GEOMETRIES_3D}))


def split_service_fields(parameters: Any) -> tuple[Any, list[str]]:
    """Remove the service's own fields from a parameter mapping (a CLI file may set them)."""
    if not isinstance(parameters, dict):
        return parameters, []
    ignored = sorted(k for k in parameters if k in SERVICE_FIELDS)
    return {k: v for k, v in parameters.items() if k not in SERVICE_FIELDS}, ignored
