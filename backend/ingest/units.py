"""Lab unit tokens to SI factors.

Tokens are matched case-insensitively after dropping spaces, ``.``, ``·``, ``*``, ``^`` and
turning ``³``/``²`` into digits, so ``mPa s``, ``mPa.s``, ``cm^3/h`` and ``cm³/hr`` all work.
Temperature is not a factor (it has an offset): :func:`to_celsius` converts to degrees Celsius,
the unit the metadata keeps (``temperature_c``). Gauge and absolute pressure tokens (``psig``,
``psia``, ``barg``, ``bara``) share a factor; :func:`pressure_reference` tells them apart.
"""

from __future__ import annotations

from backend.ingest.errors import IngestError

PSI_PA = 6894.757293168
ATM_PA = 101325.0
DARCY_M2 = 9.8692e-13
MILLIDARCY_M2 = DARCY_M2 * 1e-3

PRESSURE: dict[str, float] = {
    "pa": 1.0,
    "kpa": 1e3,
    "mpa": 1e6,
    "bar": 1e5,
    "barg": 1e5,
    "bara": 1e5,
    "mbar": 1e2,
    "psi": PSI_PA,
    "psig": PSI_PA,
    "psia": PSI_PA,
    "atm": ATM_PA,
}
TIME: dict[str, float] = {
    "s": 1.0,
    "sec": 1.0,
    "secs": 1.0,
    "second": 1.0,
    "seconds": 1.0,
    "min": 60.0,
    "mins": 60.0,
    "minute": 60.0,
    "minutes": 60.0,
    "h": 3600.0,
    "hr": 3600.0,
    "hrs": 3600.0,
    "hour": 3600.0,
    "hours": 3600.0,
    "d": 86400.0,
    "day": 86400.0,
    "days": 86400.0,
}
VOLUME: dict[str, float] = {
    "m3": 1.0,
    "l": 1e-3,
    "ml": 1e-6,
    "cm3": 1e-6,
    "cc": 1e-6,
    "ul": 1e-9,
    "µl": 1e-9,
    "mm3": 1e-9,
}
VISCOSITY: dict[str, float] = {
    "pas": 1.0,
    "mpas": 1e-3,
    "cp": 1e-3,
    "p": 0.1,
}
LENGTH: dict[str, float] = {
    "m": 1.0,
    "cm": 1e-2,
    "mm": 1e-3,
    "um": 1e-6,
    "µm": 1e-6,
    "in": 0.0254,
    "inch": 0.0254,
    "ft": 0.3048,
}
DENSITY: dict[str, float] = {
    "kg/m3": 1.0,
    "g/cm3": 1e3,
    "g/cc": 1e3,
    "g/ml": 1e3,
    "kg/l": 1e3,
}
PERMEABILITY: dict[str, float] = {
    "m2": 1.0,
    "d": DARCY_M2,
    "darcy": DARCY_M2,
    "md": DARCY_M2 * 1e-3,
    "um2": 1e-12,
    "µm2": 1e-12,
}
TEMPERATURE = ("c", "°c", "degc", "k", "f", "°f", "degf")

#: Accepted tokens as a lab would write them, for error messages.
ACCEPTED: dict[str, str] = {
    "pressure": "psi, psia, psig, kPa, bar, barg, bara, mbar, MPa, Pa, atm",
    "time": "s, sec, min, h, hr, d",
    "rate": "cm3/h, cc/h, mL/h, mL/min, cm3/min, cm3/s, L/h, m3/s (any volume of m3, L, mL, cm3, cc, uL over s, min, h)",
    "volume": "m3, L, mL, cm3, cc",
    "viscosity": "cP, mPa s, Pa s, P",
    "length": "m, cm, mm, um, in, ft",
    "density": "kg/m3, g/cm3, g/mL, kg/L",
    "permeability": "m2, D, mD, um2",
    "temperature": "C, K, F",
}


def normalise_token(token: str) -> str:
    """Canonical form of a unit token: lower case, no spaces/dots/carets, superscripts as digits."""
    t = token.strip().lower()
    t = t.replace("³", "3").replace("²", "2").replace("μ", "µ")
    for ch in " .·*^_":
        t = t.replace(ch, "")
    return t


def _lookup_rate(t: str) -> float | None:
    if "/" not in t:
        return None
    vol, _, per = t.partition("/")
    if vol in VOLUME and per in TIME:
        return VOLUME[vol] / TIME[per]
    return None


def _lookup_density(t: str) -> float | None:
    if t in DENSITY:
        return DENSITY[t]
    if "/" in t:
        mass, _, vol = t.partition("/")
        masses = {"kg": 1.0, "g": 1e-3}
        if mass in masses and vol in VOLUME:
            return masses[mass] / VOLUME[vol]
    return None


def unit_factor(
    quantity: str,
    token: str,
    *,
    field: str | None = None,
    column: str | None = None,
    line: int | None = None,
) -> float:
    """SI factor for ``token`` of ``quantity`` (pressure, time, rate, volume, viscosity, length,
    density, permeability); unknown tokens raise IngestError naming the field/column and the
    accepted units."""
    t = normalise_token(token)
    factor: float | None
    if quantity == "rate":
        factor = _lookup_rate(t)
    elif quantity == "density":
        factor = _lookup_density(t)
    else:
        table = {
            "pressure": PRESSURE,
            "time": TIME,
            "volume": VOLUME,
            "viscosity": VISCOSITY,
            "length": LENGTH,
            "permeability": PERMEABILITY,
        }[quantity]
        factor = table.get(t)
    if factor is None:
        raise IngestError(
            f"unknown {quantity} unit {token!r}",
            field=field,
            column=column,
            line=line,
            expected=f"one of: {ACCEPTED[quantity]}",
        )
    return factor


def pressure_reference(token: str) -> str | None:
    """'gauge', 'absolute', or None when the token does not say (psi, bar, kPa, ...)."""
    t = normalise_token(token)
    if t in ("psig", "barg"):
        return "gauge"
    if t in ("psia", "bara"):
        return "absolute"
    return None


def to_celsius(value: float, token: str, *, field: str | None = None, line: int | None = None) -> float:
    """Temperature in degrees Celsius from a value in C, K or F."""
    t = normalise_token(token).replace("°", "").replace("deg", "")
    if t in ("c", "celsius"):
        return value
    if t in ("k", "kelvin"):
        return value - 273.15
    if t in ("f", "fahrenheit"):
        return (value - 32.0) * 5.0 / 9.0
    raise IngestError(
        f"unknown temperature unit {token!r}",
        field=field,
        line=line,
        expected=f"one of: {ACCEPTED['temperature']}",
    )
