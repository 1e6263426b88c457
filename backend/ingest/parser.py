"""Slim-tube pressure logs (bytes) to SI arrays.

Layout understood: optional metadata lines (``key: value``, ``key=value``, ``key;value``,
``key,value``), then a header row, then data rows; blank lines, lines of delimiters only, and
comment lines (``#``, ``//``) may appear anywhere. The delimiter (tab, semicolon or comma, in
that order of preference when several fit) is sniffed from the last lines of the file; the
decimal separator is a comma when the delimiter is not and the numeric cells use one. The
header is the line just before the first row whose cells are mostly numbers or timestamps.

Rows may carry trailing empty cells, or omit trailing cells of columns that are not used; a
row with non-empty cells beyond the header, or too short to reach a used column, is ragged.
A missing-value marker (:mod:`backend.ingest.missing`) in a numeric column is NaN in the
arrays and marks the row in ``missing``; any other non-number is refused.
Elapsed-time columns are kept as logged (not shifted to zero); clock times become seconds from
the first row. When both a differential-pressure column and inlet/outlet columns exist, all are
returned; :mod:`backend.ingest.darcy` prefers the measured dP.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime

import numpy as np

from backend.ingest.columns import PRESSURE_ROLES, QUANTITY_OF_ROLE, ColumnHeader, Role, read_header
from backend.ingest.encoding import decode
from backend.ingest.errors import IngestError
from backend.ingest.missing import MARKERS_TEXT, fill_time, is_missing
from backend.ingest.timestamps import is_time_of_day, looks_like_clock, parse_clock
from backend.ingest.units import ACCEPTED, ATM_PA, pressure_reference, unit_factor

MIN_ROWS = 3
DELIMITERS = ("\t", ";", ",")
_SAMPLE_LINES = 50
_NUMBER_RE = re.compile(r"^[+-]?(\d+([.,]\d*)?|[.,]\d+)([eE][+-]?\d+)?$")
_DOT_NUMBER_RE = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")
_COMMA_DECIMAL_RE = re.compile(r"^[+-]?\d*,\d+([eE][+-]?\d+)?$")
_DOT_DECIMAL_RE = re.compile(r"^[+-]?\d*\.\d+([eE][+-]?\d+)?$")
_COMMENT_PREFIXES = ("#", "//")
_FILE_UNIT_KEYS = {
    "time": ("timeunit", "timeunits", "unittime", "unitstime"),
    "pressure": ("pressureunit", "pressureunits", "unitpressure", "unitspressure"),
    "rate": ("rateunit", "rateunits", "unitrate", "unitsrate", "flowrateunit", "flowrateunits"),
}
_HEADER_EXAMPLE = "'Time (min), Inlet Pressure (psi), Outlet Pressure (psi)'"


@dataclass(frozen=True)
class DetectedColumn:
    """A header column: its text as written, 0-based index, role, unit token and SI factor.

    ``unit_source`` says where the unit came from: ``header`` (the column), ``user`` (unit
    hints passed in), ``file`` (the metadata block); ``reference`` is ``gauge``/``absolute``/
    ``differential`` when the header or unit says so (psig, psi (a), bar abs, Pressure gauge).
    """

    name: str
    index: int
    role: str
    unit: str | None = None
    si_factor: float | None = None
    unit_source: str | None = None
    reference: str | None = None


@dataclass
class ParsedLog:
    """A parsed log in SI: seconds, pascals, m3/s; ``source_line`` is each row's 1-based line."""

    time_s: np.ndarray
    p_in_pa: np.ndarray | None
    p_out_pa: np.ndarray | None
    dp_pa: np.ndarray | None
    rate_m3_s: np.ndarray | None
    source_line: np.ndarray
    header: dict[str, str]
    columns: list[DetectedColumn]
    delimiter: str
    decimal_separator: str
    encoding: str
    start_time: datetime | None
    n_rows: int
    header_line: int = 0
    header_lines: dict[str, int] = field(default_factory=dict)
    time_kind: str = "elapsed"
    date_order: str | None = None
    warnings: list[str] = field(default_factory=list)
    missing: np.ndarray | None = None
    missing_cells: dict[str, int] = field(default_factory=dict)
    source_format: str = "text"
    sheet: str | None = None

    def __post_init__(self) -> None:
        if self.missing is None:
            self.missing = np.zeros(self.time_s.shape, dtype=bool)


def _is_content(line: str, delimiter: str | None = None) -> bool:
    s = line.strip()
    if not s or s.startswith(_COMMENT_PREFIXES):
        return False
    if delimiter is not None and not s.strip(delimiter + " \t"):
        return False
    return True


def _sniff_delimiter(content: list[str]) -> str:
    sample = content[-_SAMPLE_LINES:]
    scores: dict[str, int] = {}
    for d in DELIMITERS:
        counts: dict[int, int] = {}
        for line in sample:
            n = line.rstrip().rstrip(d).count(d)
            if n:
                counts[n] = counts.get(n, 0) + 1
        scores[d] = max(counts.values(), default=0)
    best = max(scores.values())
    if best == 0:
        raise IngestError(
            "no delimited table found",
            field="file",
            expected=f"comma, semicolon or tab separated columns with a header such as {_HEADER_EXAMPLE}",
        )
    return next(d for d in DELIMITERS if scores[d] and scores[d] >= 0.5 * best)


def _split(line: str, delimiter: str) -> list[str]:
    if '"' in line:
        try:
            return next(csv.reader([line], delimiter=delimiter))
        except (csv.Error, StopIteration):
            pass
    return line.split(delimiter)


def _strip_line(line: str, delimiter: str) -> str:
    # A leading tab is an empty first cell, not whitespace.
    return line.strip(" \r\n") if delimiter == "\t" else line.strip()


def _is_data_row(cells: list[str]) -> bool:
    # Missing-value markers count for the row's length but not as text ('0,n/a,n/a' is data).
    written = [c.strip() for c in cells if c.strip()]
    if len(written) < 2:
        return False
    filled = [c for c in written if not is_missing(c)]
    good = sum(1 for c in filled if _NUMBER_RE.match(c) or looks_like_clock(c))
    return good >= 1 and good * 2 > len(filled)


def _split_metadata(line: str, delimiter: str) -> tuple[str, str]:
    positions = [p for p in (line.find(":"), line.find("="), line.find(delimiter)) if p > 0]
    if not positions:
        return line.strip().strip('"'), ""
    p = min(positions)
    key = line[:p].strip().strip('"').strip()
    value = line[p + 1 :].strip().rstrip(delimiter + " \t").strip().strip('"').strip()
    return key, value


def _compact(key: str) -> str:
    return re.sub(r"[^0-9a-z]+", "", key.lower())


def _file_unit(header: dict[str, str], quantity: str) -> str | None:
    wanted = _FILE_UNIT_KEYS[quantity]
    for key, value in header.items():
        if _compact(key) in wanted and value:
            return value
    return None


def _decimal_separator(rows: list[list[str]], delimiter: str) -> str:
    if delimiter == ",":
        return "."
    n_comma = n_dot = 0
    for cells in rows:
        for c in cells:
            c = c.strip()
            if _COMMA_DECIMAL_RE.match(c):
                n_comma += 1
            elif _DOT_DECIMAL_RE.match(c):
                n_dot += 1
    return "," if n_comma > n_dot else "."


def _assign_roles(cells: list[ColumnHeader], first_row: list[str]) -> list[Role]:
    roles = [c.role for c in cells]
    time_idx = [i for i, r in enumerate(roles) if r == Role.TIME]
    if len(time_idx) > 1:
        numeric = [i for i in time_idx if i < len(first_row) and _NUMBER_RE.match(first_row[i].strip())]
        keep = numeric[0] if numeric else time_idx[0]
        for i in time_idx:
            if i != keep:
                roles[i] = Role.OTHER
    seen: set[Role] = set()
    for i, r in enumerate(roles):
        if r in (Role.OTHER, Role.TIME):
            continue
        if r in seen:
            roles[i] = Role.OTHER
        seen.add(r)
    return roles


def _resolve_unit(
    cell: ColumnHeader,
    role: Role,
    units: Mapping[str, str],
    header: dict[str, str],
    header_line: int,
) -> tuple[str, float, str]:
    quantity = QUANTITY_OF_ROLE[role]
    hint_field = f"{quantity}_unit"
    if cell.unit:
        token, source = cell.unit, "header"
    elif units.get(hint_field):
        token, source = units[hint_field], "user"
    elif _file_unit(header, quantity):
        token, source = _file_unit(header, quantity), "file"  # type: ignore[assignment]
    else:
        raise IngestError(
            f"no unit for column {cell.text!r}",
            line=header_line,
            column=cell.text,
            field=hint_field,
            expected=(
                f"a unit in the header, e.g. '{cell.name or quantity} ({ACCEPTED[quantity].split(',')[0]})', "
                f"or the metadata field {hint_field}; one of: {ACCEPTED[quantity]}"
            ),
        )
    field_name = hint_field if source == "user" else None
    factor = unit_factor(quantity, token, field=field_name, column=cell.text, line=header_line)
    return token, factor, source


def _numeric_slow(
    rows: list[str], lines: np.ndarray, delimiter: str, idx: list[int], names: list[str], decimal: str
) -> np.ndarray:
    out = np.empty((len(rows), len(idx)))
    comma = " with a decimal comma" if decimal == "," else ""
    expected = f"a number{comma}, or a missing value ({MARKERS_TEXT})"
    for r, line in enumerate(rows):
        cells = _split(line, delimiter)
        for k, i in enumerate(idx):
            cell = cells[i].strip().strip('"').strip() if i < len(cells) else ""
            text = cell.replace(",", ".") if decimal == "," else cell
            if _DOT_NUMBER_RE.match(text):
                out[r, k] = float(text)
            elif is_missing(cell):
                out[r, k] = np.nan
            else:
                raise IngestError(f"not a number: {cell!r}", line=int(lines[r]), column=names[k],
                                  expected=expected)
    return out


def _numeric_columns(
    rows: list[str],
    lines: np.ndarray,
    delimiter: str,
    idx: list[int],
    names: list[str],
    decimal: str,
    uniform: bool,
) -> np.ndarray:
    if not idx:
        return np.empty((len(rows), 0))
    values = None
    if uniform:
        body = "\n".join(rows)
        if decimal == ",":
            body = body.replace(",", ".")
        if '"' not in body:
            try:
                values = np.loadtxt(
                    io.StringIO(body),
                    delimiter=delimiter,
                    usecols=idx,
                    comments=None,
                    dtype=np.float64,
                    ndmin=2,
                )
            except (ValueError, IndexError):
                values = None
            complete = values is not None and values.shape == (len(rows), len(idx))
            if values is not None and not (complete and np.isfinite(values).all()):
                values = None  # the slow path tells missing markers from infinities
    if values is None:
        values = _numeric_slow(rows, lines, delimiter, idx, names, decimal)
    bad = np.isinf(values)
    if bad.any():
        r, k = np.argwhere(bad)[0]
        raise IngestError(
            f"not a finite number: {values[r, k]!r}", line=int(lines[r]), column=names[k],
            expected="a finite number",
        )
    return values


def _check_ragged(
    rows: list[str], lines: np.ndarray, delimiter: str, n_header: int, needed: int, header_line: int
) -> bool:
    """Raise for a ragged row; return whether all rows have the same raw cell count."""
    quoted = any('"' in r for r in rows)
    if quoted:
        counts = np.array([len(_split(r, delimiter)) for r in rows])
    else:
        counts = np.array([r.count(delimiter) + 1 for r in rows])
    short = counts < needed
    if short.any():
        i = int(np.argmax(short))
        raise IngestError(
            f"row has {counts[i]} cells, the header on line {header_line} has {n_header}",
            line=int(lines[i]),
            field="row",
            expected=f"{n_header} cells per row",
        )
    for long_row in np.flatnonzero(counts > n_header):
        cells = _split(rows[long_row], delimiter)
        if any(c.strip() for c in cells[n_header:]):
            n = len(cells) - next(k for k, c in enumerate(reversed(cells)) if c.strip())
            raise IngestError(
                f"row has {n} cells, the header on line {header_line} has {n_header}",
                line=int(lines[long_row]),
                field="row",
                expected=f"{n_header} cells per row",
            )
    return not quoted and bool((counts == counts[0]).all())


def _decoded_lines(raw: bytes) -> tuple[list[str], str]:
    """Decode the upload; its lines (any line ending) and the encoding name."""
    if not isinstance(raw, (bytes, bytearray, memoryview)):
        raise IngestError("upload must be bytes", field="file")
    raw = bytes(raw)
    if not raw.strip():
        raise IngestError("empty file", field="file", expected="a slim-tube pressure log")
    text, encoding = decode(raw)
    if not text.strip():
        raise IngestError("empty file", field="file", expected="a slim-tube pressure log")
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n"), encoding


def _content_positions(lines: list[str]) -> list[int]:
    """0-based positions of the lines that are neither blank nor comments."""
    content = [i for i, line in enumerate(lines) if _is_content(line)]
    if not content:
        raise IngestError("the file holds only comments and blank lines", field="file",
                          expected="a table of data")
    return content


def _header_index(lines: list[str], content: list[int], delimiter: str) -> int:
    """Index into ``content`` of the header: the line before the first data row."""
    first_data = next((k for k, i in enumerate(content) if _is_data_row(_split(lines[i], delimiter))), None)
    if first_data is None:
        raise IngestError(
            "no data rows found",
            field="file",
            expected=f"a header row such as {_HEADER_EXAMPLE} followed by rows of numbers",
        )
    if first_data == 0:
        raise IngestError(
            "no header row before the data",
            line=content[0] + 1,
            field="header",
            expected=f"a header row naming the columns, e.g. {_HEADER_EXAMPLE}",
        )
    return first_data - 1


def _metadata(
    lines: list[str], positions: list[int], delimiter: str
) -> tuple[dict[str, str], dict[str, int]]:
    """The metadata block above the header: ``key -> value`` and ``key -> 1-based line``."""
    header: dict[str, str] = {}
    header_lines: dict[str, int] = {}
    for i in positions:
        if not _is_content(lines[i], delimiter):
            continue
        key, value = _split_metadata(lines[i].strip(), delimiter)
        header[key] = value
        header_lines[key] = i + 1
    return header, header_lines


def _header_cells(line: str, delimiter: str) -> list[ColumnHeader]:
    """The header row's cells (trailing empty cells dropped), read into names and units."""
    raw_cells = _split(_strip_line(line, delimiter), delimiter)
    while raw_cells and not raw_cells[-1].strip():
        raw_cells.pop()
    return [read_header(c) for c in raw_cells]


def _body_rows(lines: list[str], header_pos: int, delimiter: str) -> tuple[list[str], np.ndarray]:
    """The data rows below the header (stripped) and their 1-based line numbers."""
    body_pos = [i for i in range(header_pos + 1, len(lines)) if _is_content(lines[i], delimiter)]
    rows = [_strip_line(lines[i], delimiter) for i in body_pos]
    return rows, np.array(body_pos, dtype=np.int64) + 1


def _require_time_and_pressure(roles: list[Role], names: list[str], header_line: int) -> None:
    found = ", ".join(repr(n) for n in names)
    if Role.TIME not in roles:
        raise IngestError(
            "no recognisable time column",
            line=header_line,
            field="time",
            expected=(
                "a column named like 'Time (min)', 'Elapsed time (h)', 'Timestamp' or 'Date Time'; "
                f"found {found}"
            ),
        )
    if Role.P_IN not in roles and Role.DP not in roles:
        raise IngestError(
            "no recognisable pressure column",
            line=header_line,
            field="pressure",
            expected=(
                "an inlet pressure column (with an outlet pressure column or a back pressure in the "
                "metadata) or a differential pressure column, e.g. 'Inlet Pressure (psi)', "
                f"'Outlet Pressure (psi)' or 'dP (kPa)'; found {found}"
            ),
        )


def _first_time(rows: list[str], delimiter: str, t_idx: int) -> str:
    """The first written time cell (a missing first time says nothing about the column)."""
    time_cells = (_split(r, delimiter) for r in rows[:_SAMPLE_LINES])
    return next((c[t_idx] for c in time_cells if t_idx < len(c) and not is_missing(c[t_idx])), "")


def _detected_columns(
    cells: list[ColumnHeader],
    roles: list[Role],
    used: list[int],
    units: Mapping[str, str],
    header: dict[str, str],
    header_line: int,
) -> list[DetectedColumn]:
    """Every header column with its role; the used ones with their unit, factor and reference."""
    columns: list[DetectedColumn] = []
    for i, (cell, role) in enumerate(zip(cells, roles)):
        if i in used:
            token, factor, source = _resolve_unit(cell, role, units, header, header_line)
            ref = None
            if role in PRESSURE_ROLES:
                ref = cell.reference if source == "header" else (pressure_reference(token) or cell.reference)
            columns.append(DetectedColumn(cell.text, i, role.value, token, factor, source, ref))
        else:
            columns.append(DetectedColumn(cell.text, i, role.value))
    return columns


def _require_rows(rows: list[str], header_line: int) -> None:
    if len(rows) < MIN_ROWS:
        raise IngestError(
            f"only {len(rows)} data row{'s' if len(rows) != 1 else ''}",
            line=header_line,
            field="rows",
            expected=f"at least {MIN_ROWS} data rows after the header",
        )


@dataclass
class _TimeAxis:
    """Seconds per row, how they were written, and the rows whose time was missing."""

    time_s: np.ndarray
    kind: str = "elapsed"
    start_time: datetime | None = None
    date_order: str | None = None
    filled: np.ndarray | None = None
    warnings: list[str] = field(default_factory=list)


def _clock_axis(
    rows: list[str],
    source_line: np.ndarray,
    delimiter: str,
    t_idx: int,
    date_idx: int | None,
    first_time: str,
    name: str,
    header_line: int,
    date_order: str | None,
) -> _TimeAxis:
    """Timestamps (a time of day joined to its date column) to seconds from the first row."""
    split_rows = [_split(r, delimiter) for r in rows]
    stamps = [c[t_idx] if t_idx < len(c) else "" for c in split_rows]
    if date_idx is not None and is_time_of_day(first_time):
        stamps = [f"{c[date_idx].strip()} {s.strip()}" for c, s in zip(split_rows, stamps)]
    written = np.array([not is_missing(s) for s in stamps])
    if written.sum() < 2:
        raise IngestError(
            "fewer than two logged times", column=name, line=header_line,
            expected="a timestamp on most rows (a missing one is filled between its neighbours)",
        )
    ct = parse_clock([s for s, w in zip(stamps, written) if w], source_line[written], name, date_order)
    time_s = np.full(len(rows), np.nan)
    time_s[written] = ct.elapsed_s
    filled = None
    if not written.all():
        time_s = fill_time(time_s)
        filled = ~written
    return _TimeAxis(time_s, ct.kind, ct.start_time, ct.date_order, filled, list(ct.warnings))


def _elapsed_axis(time_s: np.ndarray, name: str, header_line: int) -> _TimeAxis:
    """Elapsed times as logged, their gaps filled between neighbours."""
    if np.count_nonzero(~np.isnan(time_s)) < 2:
        raise IngestError("fewer than two logged times", column=name, line=header_line,
                          expected="a time on most rows (a missing time is filled between its neighbours)")
    return _TimeAxis(fill_time(time_s))


def _require_monotone_time(time_s: np.ndarray, source_line: np.ndarray, name: str) -> None:
    back = np.flatnonzero(np.diff(time_s) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise IngestError(
            f"time goes backwards: {time_s[i]:g} s after {time_s[i - 1]:g} s",
            line=int(source_line[i]),
            column=name,
            expected="times that never decrease",
        )


def _same_reference(
    p_in: np.ndarray | None,
    p_out: np.ndarray | None,
    ref_in: str | None,
    ref_out: str | None,
    warnings: list[str],
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Inlet and outlet on one reference: a gauge side raised by 1 atm when the other is absolute."""
    if p_in is not None and p_out is not None and ref_in and ref_out and ref_in != ref_out:
        if ref_in == "gauge":
            p_in = p_in + ATM_PA
        else:
            p_out = p_out + ATM_PA
        warnings.append("inlet and outlet differ in gauge/absolute; gauge side raised by 1 atm")
    return p_in, p_out


def parse_log(raw: bytes, *, units: Mapping[str, str] | None = None) -> ParsedLog:
    """Parse an uploaded log into SI arrays.

    ``units`` gives unit hints for columns whose header carries none (``pressure_unit``,
    ``time_unit``, ``rate_unit``) and ``date_order`` (``DMY``/``MDY``) for ambiguous dates.
    A unit written in the column header wins over a hint; a hint wins over the file's own
    metadata block. Raises IngestError only.
    """
    # Layout: lines, delimiter, metadata block, header row, data rows.
    lines, encoding = _decoded_lines(raw)
    units = dict(units or {})
    content = _content_positions(lines)
    delimiter = _sniff_delimiter([lines[i] for i in content])
    header_at = _header_index(lines, content, delimiter)
    header_pos = content[header_at]
    header_line = header_pos + 1
    header, header_lines = _metadata(lines, content[:header_at], delimiter)
    cells = _header_cells(lines[header_pos], delimiter)
    rows, source_line = _body_rows(lines, header_pos, delimiter)

    # Columns: roles, which are used, their units.
    roles = _assign_roles(cells, _split(rows[0], delimiter) if rows else [])
    names = [c.text for c in cells]
    _require_time_and_pressure(roles, names, header_line)
    t_idx = roles.index(Role.TIME)
    first_time = _first_time(rows, delimiter, t_idx)
    clock = bool(first_time) and not _NUMBER_RE.match(first_time.strip())
    used = [i for i, r in enumerate(roles)
            if r in (*PRESSURE_ROLES, Role.RATE) or (r == Role.TIME and not clock)]
    date_idx = roles.index(Role.DATE) if clock and Role.DATE in roles else None
    columns = _detected_columns(cells, roles, used, units, header, header_line)

    # Values: row checks, decimal separator, numbers in SI, missing cells.
    _require_rows(rows, header_line)
    needed = max(used + [t_idx] + ([date_idx] if date_idx is not None else [])) + 1
    uniform = _check_ragged(rows, source_line, delimiter, len(cells), needed, header_line)
    sample = rows[:_SAMPLE_LINES] + rows[-_SAMPLE_LINES:]
    decimal = _decimal_separator([_split(r, delimiter) for r in sample], delimiter)
    values = _numeric_columns(rows, source_line, delimiter, used, [names[i] for i in used], decimal, uniform)
    by_role = {roles[i]: values[:, k] * columns[i].si_factor for k, i in enumerate(used)}
    gaps = np.isnan(values)
    missing = gaps.any(axis=1)
    missing_cells = {names[i]: int(gaps[:, k].sum()) for k, i in enumerate(used) if gaps[:, k].any()}

    # Time axis, then the pressures on one reference.
    if clock:
        axis = _clock_axis(rows, source_line, delimiter, t_idx, date_idx, first_time, names[t_idx],
                           header_line, units.get("date_order"))
        if axis.filled is not None:
            missing = missing | axis.filled
            missing_cells[names[t_idx]] = int(axis.filled.sum())
    else:
        axis = _elapsed_axis(by_role[Role.TIME], names[t_idx], header_line)
    _require_monotone_time(axis.time_s, source_line, names[t_idx])
    warnings = axis.warnings
    reference = {role: columns[roles.index(role)].reference
                 for role in (Role.P_IN, Role.P_OUT) if role in roles}
    p_in, p_out = _same_reference(by_role.get(Role.P_IN), by_role.get(Role.P_OUT), reference.get(Role.P_IN),
                                  reference.get(Role.P_OUT), warnings)

    return ParsedLog(
        time_s=np.ascontiguousarray(axis.time_s, dtype=np.float64),
        p_in_pa=p_in,
        p_out_pa=p_out,
        dp_pa=by_role.get(Role.DP),
        rate_m3_s=by_role.get(Role.RATE),
        source_line=source_line,
        header=header,
        columns=columns,
        delimiter=delimiter,
        decimal_separator=decimal,
        encoding=encoding,
        start_time=axis.start_time,
        n_rows=len(rows),
        header_line=header_line,
        header_lines=header_lines,
        time_kind=axis.kind,
        date_order=axis.date_order,
        warnings=warnings,
        missing=missing,
        missing_cells=missing_cells,
    )
