"""Experiment metadata: a validated pydantic model in SI, and its lab-unit entry points.

Metadata comes from two places: the ``key: value`` block at the top of the file (lab units,
converted by :func:`metadata_from_header`) and the user's JSON (SI field names). The user's
value wins for every field it gives that is not ``null``. :func:`build_metadata` turns every
validation problem into one IngestError: the first problem in ``message``/``field``/``line``,
all of them in ``errors``.

Choices: ``pore_volume_m3`` left out is computed as ``porosity * pi/4 * D^2 * L``
(``pore_volume_source`` says which). ``heptane_fraction`` is a volume fraction unless
``heptane_fraction_basis`` is ``mass``. A measured ``viscosity_pa_s`` wins over blending.
``temperature_c`` is in degrees Celsius. Unknown fields are rejected (to catch typos).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from datetime import date
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)

from backend.ingest.columns import split_header_cell
from backend.ingest.errors import IngestError
from backend.ingest.units import ACCEPTED, to_celsius, unit_factor
from backend.ingest.viscosity import HEPTANE_DENSITY_KG_M3, MEASURED, OIL_DENSITY_KG_M3, blend

TUBE_LENGTH_M = 18.3
TUBE_INNER_DIAMETER_M = 6.2e-3
POROSITY = 0.27
PRESSURE_LIMIT_PA = 28e6

Viscosity = Annotated[float, Field(ge=1e-5, le=1e4)]


class FieldError(ValueError):
    """A cross-field check that belongs to one named field."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class ExperimentMetadata(BaseModel):
    """What the log alone does not say, in SI units (names carry the unit)."""

    model_config = ConfigDict(extra="forbid", str_strip_whitespace=True)

    name: str = Field(min_length=1, max_length=200)
    test_date: date | None = None
    temperature_c: float | None = Field(None, ge=-50, le=400)
    tube_length_m: float = Field(TUBE_LENGTH_M, ge=0.01, le=1000)
    tube_inner_diameter_m: float = Field(TUBE_INNER_DIAMETER_M, ge=1e-4, le=0.5)
    porosity: float = Field(POROSITY, gt=0, lt=1)
    pore_volume_m3: float | None = Field(None, gt=0, le=1.0)
    viscosity_pa_s: Viscosity | None = None
    oil_viscosity_pa_s: Viscosity | None = None
    heptane_viscosity_pa_s: Viscosity | None = None
    heptane_fraction: float | None = Field(None, ge=0, le=1)
    heptane_fraction_basis: Literal["volume", "mass"] = "volume"
    oil_density_kg_m3: float = Field(OIL_DENSITY_KG_M3, ge=500, le=1500)
    heptane_density_kg_m3: float = Field(HEPTANE_DENSITY_KG_M3, ge=500, le=1000)
    viscosity_rule: Literal["refutas", "arrhenius"] = "refutas"
    rate_m3_s: float | None = Field(None, gt=0, le=1e-3)
    back_pressure_pa: float | None = Field(None, ge=0, le=1e8)
    baseline_start_s: float | None = Field(None, ge=0)
    baseline_end_s: float | None = Field(None, ge=0)
    k0_m2: float | None = Field(None, ge=1e-20, le=1e-6)
    pressure_limit_pa: float = Field(PRESSURE_LIMIT_PA, gt=0, le=1e9)
    notes: str | None = Field(None, max_length=5000)
    pressure_unit: str | None = None
    time_unit: str | None = None
    rate_unit: str | None = None
    date_order: Literal["DMY", "MDY"] | None = None

    _pore_volume_source: str = PrivateAttr("given")

    @field_validator("pressure_unit", "time_unit", "rate_unit")
    @classmethod
    def _known_unit(cls, v: str | None, info: Any) -> str | None:
        if v is not None:
            quantity = info.field_name.removesuffix("_unit")
            try:
                unit_factor(quantity, v)
            except IngestError as e:
                raise ValueError(f"{e.message}; {e.expected}") from None
        return v

    @field_validator("date_order", mode="before")
    @classmethod
    def _upper(cls, v: Any) -> Any:
        return v.strip().upper() if isinstance(v, str) else v

    @model_validator(mode="after")
    def _consistent(self) -> ExperimentMetadata:
        if self.viscosity_pa_s is None:
            missing = [
                f
                for f in ("oil_viscosity_pa_s", "heptane_viscosity_pa_s", "heptane_fraction")
                if getattr(self, f) is None
            ]
            if missing:
                raise FieldError(
                    "viscosity_pa_s",
                    "a mixture viscosity is needed: give viscosity_pa_s, or oil_viscosity_pa_s, "
                    "heptane_viscosity_pa_s and heptane_fraction to blend (missing: "
                    + ", ".join(missing) + ")",
                )
        if (
            self.baseline_start_s is not None
            and self.baseline_end_s is not None
            and self.baseline_end_s <= self.baseline_start_s
        ):
            raise FieldError("baseline_end_s", "baseline_end_s must be after baseline_start_s")
        if self.pore_volume_m3 is None:
            self.pore_volume_m3 = self.porosity * self.area_m2 * self.tube_length_m
            self._pore_volume_source = "computed"
        return self

    @property
    def area_m2(self) -> float:
        """Tube cross-section pi/4 D^2."""
        return math.pi / 4.0 * self.tube_inner_diameter_m**2

    @property
    def pore_volume_source(self) -> str:
        """'given' or 'computed' (porosity * area * length)."""
        return self._pore_volume_source

    def mixture_viscosity(self) -> tuple[float, str]:
        """(viscosity in Pa s, 'measured' | 'refutas' | 'arrhenius')."""
        if self.viscosity_pa_s is not None:
            return self.viscosity_pa_s, MEASURED
        assert self.oil_viscosity_pa_s and self.heptane_viscosity_pa_s and self.heptane_fraction is not None
        return blend(
            self.oil_viscosity_pa_s,
            self.heptane_viscosity_pa_s,
            self.heptane_fraction,
            basis=self.heptane_fraction_basis,
            rule=self.viscosity_rule,
            rho_oil=self.oil_density_kg_m3,
            rho_heptane=self.heptane_density_kg_m3,
        )


# --- the file's metadata block -------------------------------------------------------------

_KEYS: dict[str, tuple[str, str]] = {}
for _field, _quantity, _keys in (
    ("name", "text", "sample samplename name run runname test testname experiment experimentname"),
    ("test_date", "date", "date testdate experimentdate rundate"),
    ("temperature_c", "temperature", "temperature temp testtemperature oventemperature"),
    ("tube_length_m", "length", "tubelength length slimtubelength"),
    ("tube_inner_diameter_m", "length", "tubeid tubeinnerdiameter innerdiameter id diameter tubediameter"),
    ("porosity", "fraction", "porosity"),
    ("pore_volume_m3", "volume", "porevolume pv"),
    ("viscosity_pa_s", "viscosity", "viscosity mixtureviscosity fluidviscosity mu"),
    ("oil_viscosity_pa_s", "viscosity", "oilviscosity crudeviscosity"),
    ("heptane_viscosity_pa_s", "viscosity", "heptaneviscosity nheptaneviscosity c7viscosity"),
    ("heptane_fraction", "fraction",
     "heptanefraction nheptanefraction heptane heptaneratio heptanecontent c7fraction"),
    ("oil_density_kg_m3", "density", "oildensity crudedensity"),
    ("heptane_density_kg_m3", "density", "heptanedensity nheptanedensity"),
    ("viscosity_rule", "text", "viscosityrule blendingrule mixingrule"),
    ("rate_m3_s", "rate", "rate flowrate injectionrate pumprate q"),
    ("back_pressure_pa", "pressure", "backpressure bpr outletpressure"),
    ("baseline_start_s", "time", "baselinestart"),
    ("baseline_end_s", "time", "baselineend"),
    ("k0_m2", "permeability", "k0 absolutepermeability initialpermeability permeability"),
    ("notes", "text", "notes note comment comments description remarks"),
    ("pressure_unit", "text", "pressureunit pressureunits unitpressure"),
    ("time_unit", "text", "timeunit timeunits unittime"),
    ("rate_unit", "text", "rateunit rateunits unitrate"),
    ("date_order", "text", "dateorder"),
):
    for _k in _keys.split():
        _KEYS[_k] = (_field, _quantity)

_VALUE_RE = re.compile(r"^\s*(?P<num>[+-]?(?:\d+(?:[.,]\d*)?|[.,]\d+)(?:[eE][+-]?\d+)?)\s*(?P<unit>.*?)\s*$")
_DATE_RE = re.compile(r"^\s*(\d{1,2})[./-](\d{1,2})[./-](\d{4})\s*$")


def match_header_key(key: str) -> str | None:
    """The metadata field a header key maps to (``'Tube length (m)'`` -> ``tube_length_m``), or None."""
    cell = split_header_cell(key)
    return _KEYS.get(re.sub(r"[^0-9a-z]+", "", cell.name.lower()), (None, ""))[0]


def _number(value: str, field: str, line: int | None, example: str) -> tuple[float, str]:
    m = _VALUE_RE.match(value)
    if not m:
        raise IngestError(f"not a number: {value!r}", field=field, line=line, expected=example)
    return float(m["num"].replace(",", ".")), m["unit"]


def _header_date(value: str, line: int | None) -> date:
    try:
        return date.fromisoformat(value.strip()[:10])
    except ValueError:
        pass
    m = _DATE_RE.match(value)
    if m:
        a, b, y = int(m[1]), int(m[2]), int(m[3])
        day, month = (b, a) if b > 12 else (a, b)
        try:
            return date(y, month, day)
        except ValueError:
            pass
    raise IngestError(
        f"not a date: {value!r}", field="test_date", line=line,
        expected="a date such as 2024-03-05 or 05.03.2024",
    )


def _convert(field: str, quantity: str, value: str, key_unit: str | None, line: int | None) -> Any:
    if quantity == "text":
        return value
    if quantity == "date":
        return _header_date(value, line)
    if quantity == "fraction":
        num, unit = _number(value, field, line, "a fraction such as 0.27 or 27 %")
        unit = (unit or key_unit or "").lower().replace(" ", "")
        result: dict[str, Any] = {}
        if unit.startswith("%") or unit.endswith("%") or "%" in unit:
            num /= 100.0
        if field == "heptane_fraction":
            if any(t in unit for t in ("wt", "mass", "w/w", "m/m")):
                result["heptane_fraction_basis"] = "mass"
            elif any(t in unit for t in ("vol", "v/v")):
                result["heptane_fraction_basis"] = "volume"
        result[field] = num
        return result
    example = f"a number with a unit, e.g. '{value} {ACCEPTED.get(quantity, '').split(',')[0]}'"
    num, unit = _number(value, field, line, example)
    unit = unit or key_unit or ""
    if quantity == "temperature":
        if not unit:
            raise IngestError("temperature needs a unit", field=field, line=line, expected="C, K or F")
        return to_celsius(num, unit, field=field, line=line)
    if not unit:
        raise IngestError(
            f"{value!r} has no unit", field=field, line=line,
            expected=f"{example}; one of: {ACCEPTED[quantity]}",
        )
    return num * unit_factor(quantity, unit, field=field, line=line)


def metadata_from_header(header: Mapping[str, str], lines: Mapping[str, int] | None = None) -> dict[str, Any]:
    """Recognised keys of the file's metadata block as metadata fields in SI.

    Values are numbers with a unit (``Rate: 60 cm3/h``, ``Viscosity: 1,2 cP``, or the unit in
    the key: ``Tube length (m): 18.3``); dimensional values without a unit are rejected rather
    than guessed. Fractions may be plain or in %. Unrecognised keys are ignored.
    """
    lines = lines or {}
    out: dict[str, Any] = {}
    for key, value in header.items():
        cell = split_header_cell(key)
        field, quantity = _KEYS.get(re.sub(r"[^0-9a-z]+", "", cell.name.lower()), (None, ""))
        if field is None or not value.strip():
            continue
        converted = _convert(field, quantity, value.strip(), cell.unit, lines.get(key))
        if isinstance(converted, dict):
            out.update(converted)
        else:
            out[field] = converted
    return out


_BOUNDS = (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<"))


def _range_text(field: str, ctx: Mapping[str, Any]) -> str | None:
    """'a value >= 0.01 and <= 1000' from the field's declared bounds (or the error's own)."""
    info = ExperimentMetadata.model_fields.get(field)
    metadata = list(info.metadata) if info is not None else []
    if info is not None and not metadata:
        for arg in getattr(info.annotation, "__args__", ()):  # Annotated[...] | None
            metadata += getattr(arg, "__metadata__", [])
            for m in getattr(arg, "__metadata__", []):
                metadata += getattr(m, "metadata", [])
    bounds = {name: getattr(m, name) for m in metadata for name, _ in _BOUNDS if hasattr(m, name)}
    bounds = bounds or {name: ctx[name] for name, _ in _BOUNDS if name in ctx}
    parts = [f"{op} {bounds[name]:g}" for name, op in _BOUNDS if name in bounds]
    return "a value " + " and ".join(parts) if parts else None


def build_metadata(
    header_fields: Mapping[str, Any],
    user: Mapping[str, Any],
    *,
    field_lines: Mapping[str, int] | None = None,
) -> ExperimentMetadata:
    """Validated metadata from the file's fields overlaid by the user's (user wins, nulls skipped).

    ``field_lines`` maps header-derived fields to their line in the file, for error messages.
    """
    if not isinstance(user, Mapping):
        raise IngestError("metadata must be a JSON object", field="metadata", expected="an object of fields")
    merged = dict(header_fields)
    from_user = {k for k, v in user.items() if v is not None}
    merged.update({k: user[k] for k in from_user})
    field_lines = field_lines or {}
    try:
        return ExperimentMetadata(**merged)
    except ValidationError as exc:
        errors = []
        for err in exc.errors():
            cause = (err.get("ctx") or {}).get("error")
            field = (cause.field if isinstance(cause, FieldError)
                     else ".".join(str(p) for p in err["loc"]) or None)
            msg = str(cause) if isinstance(cause, FieldError) else err["msg"]
            if err["type"] == "extra_forbidden":
                msg = "unknown metadata field"
            entry: dict[str, Any] = {"message": f"{field}: {msg}" if field else msg}
            if field:
                entry["field"] = field
                if field not in from_user and field in field_lines:
                    entry["line"] = field_lines[field]
                expected = _range_text(field, err.get("ctx") or {})
                if expected and err["type"] in ("greater_than", "greater_than_equal",
                                                "less_than", "less_than_equal"):
                    entry["expected"] = expected
                elif err["type"] == "missing":
                    entry["expected"] = "a value"
            errors.append(entry)
        first = errors[0]
        raise IngestError(
            first["message"],
            field=first.get("field"),
            line=first.get("line"),
            expected=first.get("expected"),
            errors=errors,
        ) from None
