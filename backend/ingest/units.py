"""Lab unit tokens to SI factors, read by the pint units library.

Why pint: it is the maintained, widely used units library for Python; its definitions
already hold every unit lab software writes (psi, bar, kgf/cm2, inH2O, mmHg, torr, cc, mL,
hr, cP, ...), it reads compound expressions (``cm^3/hr``, ``mPa*s``) and checks their
dimension, so ``cm3/h`` given for a pressure is refused instead of converted. Its registry is
built once per process with exact rational arithmetic (``Fraction``), so a factor is the
exact definition rounded once (1 ft is 0.3048, not 0.30479999999999996).

What pint cannot know is how lab files spell things, and that is the only table kept here:

* tokens are tried as written, then in lower case (``PSI``, ``ML/MIN``, ``CC/Min``);
  superscripts (``cm³``), bare exponents (``cm3``), ``^`` and separators between unit words
  (``mPa s``, ``mPa.s``, ``mPa·s``) are rewritten for pint;
* a few spellings mean something else to pint or nothing at all: ``MPa`` in any case is
  megapascal for a pressure (no lab logs millipascal) and ``mPa s`` in any case is
  millipascal second for a viscosity; ``D``/``mD`` are darcy and millidarcy (pint's ``D``
  is the debye) with the project's 1 D = 9.8692e-13 m2; ``cps`` is centipoise; ``kg/cm2``
  for a pressure is kilogram-force per cm2 (``ksc``); ``inH2O``/``inWC``/``mmHg``/``inHg``/
  ``cmH2O`` with or without a space or underscore are pint's conventional water and mercury
  columns (1 inH2O = 249.08891 Pa, 1 mmHg = 133.322387415 Pa);
* a pressure unit may carry a gauge/absolute/differential marker in any usual spelling
  (:func:`split_reference`): suffix letters (``psig``, ``barg``, ``bara``, ``kPaa``,
  ``kg/cm2g``, ``psid``), a separate word (``psi g``, ``kPa abs``, ``bar gauge``,
  ``psi, absolute``), in brackets or parentheses (``bar(g)``, ``psi [a]``, ``kPa (abs)``).
  The marker does not change the factor; :func:`pressure_reference` reports it.

Temperature is not a factor (it has an offset): :func:`to_celsius` converts to degrees
Celsius, the unit the metadata keeps (``temperature_c``).
"""

from __future__ import annotations

import re
from fractions import Fraction
from functools import lru_cache
from typing import TYPE_CHECKING

from backend.ingest.errors import IngestError

if TYPE_CHECKING:
    import pint

PSI_PA = 6894.757293168361  # 1 lbf/in2, by definition of the pound and g0
ATM_PA = 101325.0
DARCY_M2 = 9.8692e-13
MILLIDARCY_M2 = DARCY_M2 * 1e-3

#: The SI unit each quantity converts to (what the factor multiplies into).
SI_UNITS: dict[str, str] = {
    "pressure": "Pa",
    "time": "s",
    "rate": "m**3/s",
    "volume": "m**3",
    "viscosity": "Pa*s",
    "length": "m",
    "density": "kg/m**3",
    "permeability": "m**2",
}

#: Accepted tokens as a lab would write them, for error messages.
ACCEPTED: dict[str, str] = {
    "pressure": (
        "psi, kPa, bar, mbar, MPa, Pa, hPa, atm, kg/cm2 (kgf/cm2, ksc), inH2O, cmH2O, mmHg, inHg, "
        "torr, each optionally marked gauge/absolute/differential: psig, psia, psid, barg, bara, "
        "psi g, kPa abs, bar(g), psi [a], psi gauge"
    ),
    "time": "s, sec, min, h, hr, hrs, d, day (singular or plural)",
    "rate": (
        "cm3/h, cc/h, mL/h, ml/hr, mL/min, cc/min, cm3/min, cm3/s, L/h, L/min, m3/s "
        "(any volume of m3, L, mL, cm3, cc, uL over s, min, h, hr, d)"
    ),
    "volume": "m3, L, mL, cm3, cc, uL",
    "viscosity": "cP, cps, mPa s, mPa.s, Pa s, P",
    "length": "m, cm, mm, um, in, ft",
    "density": "kg/m3, g/cm3, g/cc, g/mL, kg/L",
    "permeability": "m2, D, mD, um2",
    "temperature": "C, K, F",
}

# Lab spellings pint reads differently or not at all: (quantity, compact lower-case token)
# -> pint expression. Everything else goes to pint as written.
_LAB_SPELLINGS: dict[str, dict[str, str]] = {
    "pressure": {
        "mpa": "MPa", "kpa": "kPa", "hpa": "hPa", "pa": "Pa",
        "kg/cm2": "kgf/cm**2", "kgf/cm2": "kgf/cm**2", "kgcm2": "kgf/cm**2", "ksc": "kgf/cm**2",
        "inh2o": "inH2O", "inchh2o": "inH2O", "inchesh2o": "inH2O", "inwc": "inH2O",
        "inwg": "inH2O", "cmh2o": "cmH2O", "mmh2o": "mmH2O", "mmwc": "mmH2O",
        "mmhg": "mmHg", "inhg": "inHg", "cmhg": "cmHg", "torr": "torr",
    },
    "viscosity": {"mpas": "mPa*s", "cp": "cP", "cps": "cP", "pas": "Pa*s", "p": "P",
                  "centipoise": "cP", "poise": "P"},
    "permeability": {"d": "darcy_lab", "darcy": "darcy_lab", "darcies": "darcy_lab",
                     "md": "millidarcy_lab", "millidarcy": "millidarcy_lab",
                     "millidarcies": "millidarcy_lab"},
}

_MARKERS = {
    "g": "gauge", "gauge": "gauge", "gage": "gauge", "ga": "gauge", "gau": "gauge",
    "a": "absolute", "abs": "absolute", "absolute": "absolute",
    "d": "differential", "diff": "differential", "differential": "differential",
}
_MARKER_WORDS = "|".join(sorted(_MARKERS, key=len, reverse=True))
_BRACKETED_MARKER = re.compile(rf"^(?P<unit>.*?)[\s,_\-.]*[\(\[]\s*(?P<m>{_MARKER_WORDS})\.?\s*[\)\]]$", re.I)
_WORD_MARKER = re.compile(rf"^(?P<unit>.*?\S)[\s,_\-.]+(?P<m>{_MARKER_WORDS})\.?$", re.I)
_ATTACHED_MARKER = re.compile(r"^(?P<unit>.+?)(?P<m>abs|g|a|d)\.?$", re.I)


@lru_cache(maxsize=1)
def registry() -> pint.UnitRegistry:
    """The process's unit registry (built on first use: about a second), with exact factors."""
    import pint

    ureg: pint.UnitRegistry = pint.UnitRegistry(non_int_type=Fraction)
    ureg.define(f"darcy_lab = {Fraction(str(DARCY_M2))} * meter ** 2")
    ureg.define(f"millidarcy_lab = {Fraction(str(MILLIDARCY_M2))} * meter ** 2")
    return ureg


def normalise_token(token: str) -> str:
    """Canonical compact form of a unit token: lower case, no spaces/dots/carets/asterisks,
    superscripts as digits (``'cm³/h'`` -> ``'cm3/h'``, ``'mPa s'`` -> ``'mpas'``)."""
    t = token.strip().lower()
    t = t.replace("³", "3").replace("²", "2").replace("μ", "µ")
    for ch in " .·*^_":
        t = t.replace(ch, "")
    return t


def _pint_expression(token: str) -> str:
    """``'cm³ / hr'`` -> ``'cm**3/hr'``, ``'mPa.s'`` -> ``'mPa*s'``: what pint's parser reads."""
    t = token.strip().replace("³", "3").replace("²", "2").replace("μ", "µ").replace("·", "*")
    t = re.sub(r"\s*/\s*", "/", t)
    t = re.sub(r"\^|\*\*", "", t)  # 'cm^3' -> 'cm3' (exponents re-added below)
    t = re.sub(r"(?<=[A-Za-zµ])([23])(?![0-9])", r"**\1", t)
    t = re.sub(r"(?<=[A-Za-zµ0-9])[\s.*]+(?=[A-Za-zµ])", "*", t)
    return t


@lru_cache(maxsize=1024)
def _si_factor(quantity: str, token: str) -> float | None:
    ureg = registry()
    spelled = _LAB_SPELLINGS.get(quantity, {}).get(normalise_token(token))
    candidates = [spelled] if spelled else []
    expression = _pint_expression(token)
    candidates += [expression, expression.lower()]
    for candidate in candidates:
        if not candidate:
            continue
        try:
            q = ureg.Quantity(Fraction(1), candidate)
            magnitude = q.to(SI_UNITS[quantity]).magnitude
        except Exception:  # noqa: BLE001 - pint's parser raises many kinds on arbitrary text
            continue
        value = float(magnitude)
        if value > 0:
            return value
    return None


def split_reference(token: str) -> tuple[str, str | None]:
    """``'psig'`` -> ``('psi', 'gauge')``, ``'kPa (abs)'`` -> ``('kPa', 'absolute')``,
    ``'psi'`` -> ``('psi', None)``: a pressure token without its gauge/absolute/differential
    marker, and the marker. A token that is a pressure unit as a whole (``mmHg``) keeps its
    last letters."""
    t = token.strip()
    for pattern in (_BRACKETED_MARKER, _WORD_MARKER):
        m = pattern.match(t)
        if m and m["unit"].strip():
            return m["unit"].strip(), _MARKERS[m["m"].lower()]
    if _si_factor("pressure", t) is None:
        m = _ATTACHED_MARKER.match(t)
        if m and _si_factor("pressure", m["unit"]) is not None:
            return m["unit"], _MARKERS[m["m"].lower()]
    return t, None


def is_unit(quantity: str, token: str) -> bool:
    """Whether ``token`` is a unit of ``quantity`` (a pressure may carry its marker)."""
    if quantity == "pressure":
        token = split_reference(token)[0]
    return bool(token.strip()) and _si_factor(quantity, token) is not None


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
    unit = split_reference(token)[0] if quantity == "pressure" else token
    factor = _si_factor(quantity, unit) if unit.strip() else None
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
    """'gauge', 'absolute', 'differential', or None when the token does not say (psi, kPa)."""
    return split_reference(token)[1]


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
