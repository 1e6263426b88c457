"""Header cells: split a name from its unit and recognise what each column holds.

:func:`read_header` is the one place that turns a column header into a role, a quantity, a
unit token and a gauge/absolute reference. A unit is found, in this order:

* in the last parenthesised or bracketed group, which may nest (``Inlet Pressure (psi)``,
  ``P_in [bar]``, ``P (bar(g))``); a marker group or word after it is the pressure
  reference (``P (psi) (g)``, ``P [bar] abs``, ``P (psi) gauge``);
* after the last comma (``Inlet pressure, psig``, in files not separated by commas);
* as the last one or two words, when they are a unit of the column's quantity and the words
  before them name the same role (``P_in psig``, ``Rate ml/min``, ``Inlet Pressure psi g``;
  ``P in`` stays an inlet pressure without a unit).

Gauge/absolute words in the name (``Inlet pressure gauge (psi)``, ``Absolute P_out (kPa)``)
also set the reference; a marker in the unit wins. Roles are found from the words of the
name, most specific first: differential pressure, rate, inlet pressure, outlet pressure,
date, time. Anything else (temperature, comments, ...) is kept as ``other`` and never parsed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import StrEnum

from backend.ingest.units import is_unit, split_reference, unit_factor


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
#: The quantity whose unit a column of each role needs.
QUANTITY_OF_ROLE: dict[Role, str] = {
    Role.TIME: "time", Role.P_IN: "pressure", Role.P_OUT: "pressure", Role.DP: "pressure",
    Role.RATE: "rate",
}

_REFERENCE_WORDS = {"g": "gauge", "gauge": "gauge", "gage": "gauge", "a": "absolute", "abs": "absolute",
                    "absolute": "absolute"}
_TRAILING_MARKER = re.compile(r"^(?P<rest>.*[\)\]])[\s,;_\-]*(?P<m>gauge|gage|absolute|abs|g|a)\.?$", re.I)
_NAME_REFERENCE = {"gauge": "gauge", "gage": "gauge", "abs": "absolute", "absolute": "absolute"}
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
    """One header cell: the text as written, the name part, the unit token if given, and a
    gauge/absolute marker written outside the unit."""

    text: str
    name: str
    unit: str | None
    reference: str | None = None


def _trailing_group(text: str) -> tuple[str, str] | None:
    """``'P (bar(g))'`` -> ``('P', 'bar(g)')``: the last balanced bracket group and what precedes it."""
    s = text.rstrip()
    if not s or s[-1] not in ")]":
        return None
    depth = 0
    for i in range(len(s) - 1, -1, -1):
        if s[i] in ")]":
            depth += 1
        elif s[i] in "([":
            depth -= 1
            if depth == 0:
                return s[:i].rstrip(), s[i + 1 : -1].strip()
    return None


def split_header_cell(text: str) -> HeaderCell:
    """``'Inlet Pressure (psi)'`` -> name ``'Inlet Pressure'``, unit ``'psi'``; a marker after
    the unit group (``'P (psi) (g)'``, ``'P [bar] abs'``) becomes ``reference``."""
    text = text.strip().strip('"').strip("'").strip()
    rest, reference, unit = text, None, None
    m = _TRAILING_MARKER.match(rest)
    if m:
        rest, reference = m["rest"], _REFERENCE_WORDS[m["m"].lower()]
    while (group := _trailing_group(rest)) is not None:
        head, inner = group
        key = inner.lower().rstrip(".")
        if key in _REFERENCE_WORDS and head:
            reference = reference or _REFERENCE_WORDS[key]
            rest = head
            continue
        if inner and head:
            unit, rest = inner, head
        break
    if unit is None:
        return HeaderCell(text, text if reference is None else rest, None, reference)
    return HeaderCell(text, rest.strip(), unit, reference)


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


@dataclass(frozen=True)
class ColumnHeader:
    """What a header says: role, the quantity its unit measures, the unit token as written
    (marker included) and the pressure reference (gauge, absolute, differential or None)."""

    text: str
    name: str
    role: Role
    quantity: str | None
    unit: str | None
    reference: str | None

    def si_factor(self, *, line: int | None = None) -> float:
        """SI factor of the header's unit; IngestError naming the column when unknown."""
        assert self.quantity is not None and self.unit is not None
        return unit_factor(self.quantity, self.unit, column=self.text, line=line)


def _unit_in_words(name: str, role: Role, quantity: str) -> tuple[str, str] | None:
    """A unit written without brackets at the end of the name: ``'Inlet pressure, psig'``,
    ``'P_in psig'``, ``'Rate ml/min'`` -> (name, unit); None when there is none."""
    if "," in name:
        head, _, tail = name.rpartition(",")
        if head.strip() and is_unit(quantity, tail.strip()):
            return head.strip(), tail.strip()
    words = name.split()
    for n in (2, 1):
        if len(words) <= n:
            continue
        head, tail = " ".join(words[:-n]), " ".join(words[-n:])
        if is_unit(quantity, tail) and detect_role(head) == role:
            return head, tail
    return None


def read_header(text: str) -> ColumnHeader:
    """The one place a column header becomes role, quantity, unit and reference
    (see the module docstring for the layouts read)."""
    cell = split_header_cell(text)
    name, unit = cell.name, cell.unit
    role = detect_role(name, unit)
    quantity = QUANTITY_OF_ROLE.get(role)
    if unit is None and quantity is not None:
        found = _unit_in_words(name, role, quantity)
        if found is not None:
            name, unit = found
    reference = None
    if role in PRESSURE_ROLES:
        if unit is not None:
            reference = split_reference(unit)[1]
        reference = reference or cell.reference
        if reference is None:
            words, _ = _words(name)
            reference = next((_NAME_REFERENCE[w] for w in words if w in _NAME_REFERENCE), None)
    return ColumnHeader(cell.text, name, role, quantity, unit, reference)
