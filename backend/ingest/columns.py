"""Header cells: split a name from its unit and recognise what each column holds.

A unit is written in parentheses or brackets at the end (``Inlet Pressure (psi)``,
``P_in [bar]``). Roles are found from the words of the name, most specific first:
differential pressure, rate, inlet pressure, outlet pressure, date, time. Anything else
(temperature, comments, ...) is kept as ``other`` and never parsed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import StrEnum


class Role(StrEnum):
    """What a column holds."""

    TIME = "time"
    DATE = "date"
    P_IN = "p_in"
    P_OUT = "p_out"
    DP = "dp"
    RATE = "rate"
    OTHER = "other"


PRESSURE_ROLES = (Role.P_IN, Role.P_OUT, Role.DP)

_UNIT_RE = re.compile(r"^(?P<name>.*?)\s*[\(\[]\s*(?P<unit>[^\)\]]*?)\s*[\)\]]\s*$")
_CAMEL_RE = re.compile(r"(?<=[a-z])(?=[A-Z][a-z])")

_PRESSURE_WORDS = {"p", "pressure", "press", "pres"}
_IN_WORDS = {"in", "inlet", "upstream", "injection", "inj", "pump", "entry"}
_OUT_WORDS = {"out", "outlet", "downstream", "back", "bpr", "exit", "production"}
_TIME_WORDS = {
    "time", "t", "elapsed", "timestamp", "datetime", "clock", "runtime", "duration",
    "zeit", "uhrzeit", "hours", "minutes", "seconds",
}
_DATE_WORDS = {"date", "datum", "day"}


@dataclass(frozen=True)
class HeaderCell:
    """One header cell: the text as written, the name part, and the unit token if given."""

    text: str
    name: str
    unit: str | None


def split_header_cell(text: str) -> HeaderCell:
    """``'Inlet Pressure (psi)'`` -> name ``'Inlet Pressure'``, unit ``'psi'``."""
    text = text.strip().strip('"').strip("'").strip()
    m = _UNIT_RE.match(text)
    if m and m.group("unit"):
        return HeaderCell(text, m.group("name").strip(), m.group("unit"))
    return HeaderCell(text, text, None)


def _words(name: str) -> tuple[list[str], str]:
    spaced = _CAMEL_RE.sub(" ", name)
    words = [w for w in re.split(r"[^0-9a-zA-Zµ]+", spaced.lower()) if w]
    compact = "".join(re.split(r"[^0-9a-zA-Z]+", name.lower()))
    return words, compact


def detect_role(name: str, unit: str | None = None) -> Role:
    """Role of a column from its name (unit already removed); a temperature unit or word
    makes it ``other`` so that ``T (C)`` is not taken for time."""
    if name.strip().startswith(("Δ", "∆")):
        return Role.DP
    words, compact = _words(name)
    ws = set(words)
    if not words or ws & {"temp", "temperature"}:
        return Role.OTHER
    if unit is not None and unit.strip().lower().lstrip("°").replace("deg", "") in {"c", "k", "f"}:
        return Role.OTHER
    if (
        compact in {"dp", "deltap", "diffp", "pdiff", "dpress", "differentialpressure", "pressuredrop"}
        or "dp" in ws
        or "differential" in ws
        or ("delta" in ws and (ws & _PRESSURE_WORDS))
        or ("pressure" in ws and "drop" in ws)
    ):
        return Role.DP
    if (
        ws & {"rate", "flow", "flowrate", "q"}
        or compact in {"q", "qinj", "flowrate", "pumprate", "injectionrate"}
    ):
        return Role.RATE
    pressureish = bool(ws & _PRESSURE_WORDS)
    if compact in {"pin", "pinlet", "p1", "pinj", "pup", "pupstream", "inletpressure", "pumppressure"} or (
        pressureish and ws & _IN_WORDS
    ) or compact == "inlet":
        return Role.P_IN
    if compact in {"pout", "poutlet", "p2", "pdown", "bpr", "backpressure", "outletpressure"} or (
        pressureish and ws & _OUT_WORDS
    ) or compact == "outlet":
        return Role.P_OUT
    if ws & {"datetime", "timestamp"} or ("date" in ws and "time" in ws):
        return Role.TIME
    if ws & _TIME_WORDS:
        return Role.TIME
    if ws & _DATE_WORDS:
        return Role.DATE
    return Role.OTHER
