"""Experiment conditions that some models need (length, area, porosity, rate, ...), in SI units.

Models that resolve the tube (deep-bed filtration, Wang-Civan) or convert between time and pore
volumes injected take a :class:`Conditions`; each registered model declares the fields it needs
(``Model.required_conditions``, plus ``Model.required_conditions_time`` when x is in seconds),
and :func:`worker.models.registry.missing_conditions` says which of those an experiment lacks,
so a service can reject the fit at submission. A leaf: it imports nothing of the model library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

# Fields that derive from others: pore volume = porosity * area * length.
_DERIVED = {"pore_volume_m3": ("porosity", "area_m2", "length_m")}


@dataclass(frozen=True)
class Conditions:
    """Conditions of one flood. Every field is optional (``None`` = not known).

    - ``length_m``: tube or core length L (m)
    - ``area_m2``: cross-section A (m2)
    - ``porosity``: initial porosity phi0 (fraction, 0 < phi0 < 1)
    - ``rate_m3_s``: injection rate q (m3/s), constant
    - ``viscosity_pa_s``: fluid viscosity mu (Pa s); no current model needs it (K/K0 is a ratio)
    - ``pore_volume_m3``: pore volume V_p (m3); derived as phi0 A L when not given
    - ``injected_concentration``: volume fraction of depositing asphaltene in the injected fluid
      (informative; the PDE models fit it as ``c_in`` unless fixed)
    - ``k0_m2``: initial permeability (m2), informative
    """

    length_m: float | None = None
    area_m2: float | None = None
    porosity: float | None = None
    rate_m3_s: float | None = None
    viscosity_pa_s: float | None = None
    pore_volume_m3: float | None = None
    injected_concentration: float | None = None
    k0_m2: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"conditions: {f.name} must be a number, got {value!r}") from None
            if not math.isfinite(number) or number <= 0.0:
                raise ValueError(f"conditions: {f.name} must be finite and > 0, got {value!r}")
            object.__setattr__(self, f.name, number)
        if self.porosity is not None and not self.porosity < 1.0:
            raise ValueError(f"conditions: porosity must be a fraction < 1, got {self.porosity}")
        if self.injected_concentration is not None and not self.injected_concentration < 1.0:
            raise ValueError("conditions: injected_concentration must be a volume fraction < 1")

    @classmethod
    def from_mapping(cls, values: dict[str, Any] | None) -> Conditions:
        """Build from a dict, ignoring ``None`` values; unknown keys are a ``ValueError``."""
        values = dict(values or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"conditions: unknown field(s) {unknown}; known: {sorted(known)}")
        return cls(**{k: v for k, v in values.items() if v is not None})

    def has(self, name: str) -> bool:
        """Whether ``name`` is known, given or derivable (pore volume from phi0, A, L)."""
        if getattr(self, name) is not None:
            return True
        return name in _DERIVED and all(getattr(self, n) is not None for n in _DERIVED[name])

    def _require(self, *names: str) -> None:
        lacking = [n for n in names if not self.has(n)]
        if lacking:
            raise ValueError(f"conditions: missing {lacking}")

    @property
    def pore_volume(self) -> float:
        """V_p (m3): as given, else phi0 A L."""
        if self.pore_volume_m3 is not None:
            return self.pore_volume_m3
        self._require("porosity", "area_m2", "length_m")
        porosity, area, length = self.porosity, self.area_m2, self.length_m
        assert porosity is not None and area is not None and length is not None  # _require checked
        return porosity * area * length

    @property
    def darcy_velocity(self) -> float:
        """u = q / A (m/s)."""
        self._require("rate_m3_s", "area_m2")
        rate, area = self.rate_m3_s, self.area_m2
        assert rate is not None and area is not None  # _require checked (neither is derived)
        return rate / area

    @property
    def interstitial_velocity(self) -> float:
        """v0 = q / (A phi0) (m/s), the initial interstitial velocity."""
        self._require("porosity")
        porosity = self.porosity
        assert porosity is not None  # _require checked (porosity is not derived)
        return self.darcy_velocity / porosity

    @property
    def seconds_per_pore_volume(self) -> float:
        """t_PV = V_p / q (s): the time to inject one pore volume (front transit time T)."""
        self._require("rate_m3_s")
        rate = self.rate_m3_s
        assert rate is not None  # _require checked (the rate is not derived)
        return self.pore_volume / rate

    def to_dict(self) -> dict[str, float | None]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def pore_volumes(x: Any, x_unit: str, conditions: Conditions | None) -> Any:
    """``x`` converted to pore volumes injected: as is for "PV", ``x / t_PV`` for "s"."""
    if x_unit == "PV":
        return x
    if x_unit == "s":
        if conditions is None:
            raise ValueError("conditions: x in seconds needs conditions to convert to PV")
        return x / conditions.seconds_per_pore_volume
    raise ValueError(f"x_unit must be 's' or 'PV' for this model, got {x_unit!r}")
