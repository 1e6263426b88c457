"""Per-point series as column-wise JSON or CSV, with lab units added on the fly."""

from __future__ import annotations

import numpy as np
import orjson

from backend.api.csv_lines import rows_side_by_side
from backend.ingest.units import MILLIDARCY_M2, PSI_PA

PA_PER_BAR = 1e5
M3_S_PER_CM3_H = 1e-6 / 3600.0

# name: (unit, stored source array, factor dividing the stored SI value)
COLUMNS: dict[str, tuple[str, str, float]] = {
    "time_s": ("s", "time_s", 1.0),
    "time_h": ("h", "time_s", 3600.0),
    "pvi": ("pore volumes", "pvi", 1.0),
    "p_in_pa": ("Pa", "p_in_pa", 1.0),
    "p_out_pa": ("Pa", "p_out_pa", 1.0),
    "dp_pa": ("Pa", "dp_pa", 1.0),
    "dp_psi": ("psi", "dp_pa", PSI_PA),
    "dp_bar": ("bar", "dp_pa", PA_PER_BAR),
    "rate_m3_s": ("m3/s", "rate_m3_s", 1.0),
    "rate_cm3_h": ("cm3/h", "rate_m3_s", M3_S_PER_CM3_H),
    "k_m2": ("m2", "k_m2", 1.0),
    "k_md": ("mD", "k_m2", MILLIDARCY_M2),
    "k_over_k0": ("1", "k_over_k0", 1.0),
    "flags": ("bitmask", "flags", 1.0),
    "segment": ("segment index (rate steps)", "segment", 1.0),
    "k_over_k0_segment": ("1 (K0 of the point's segment)", "k_over_k0_segment", 1.0),
    "source_line": ("line of the uploaded file", "source_line", 1.0),
}


DEFAULT_COLUMNS = ("time_s", "time_h", "pvi", "dp_pa", "rate_m3_s", "k_m2", "k_md", "k_over_k0",
                   "flags")


def select_columns(requested: str | None) -> tuple[str, ...]:
    """Column names from a ``columns=`` query value: a comma list, ``all``, or the default."""
    if requested is None or not requested.strip():
        return DEFAULT_COLUMNS
    if requested.strip() == "all":
        return tuple(COLUMNS)
    names = tuple(n.strip() for n in requested.split(",") if n.strip())
    unknown = [n for n in names if n not in COLUMNS]
    if unknown:
        raise ValueError(f"columns: unknown column {unknown[0]!r}; expected a comma-separated "
                         f"list of {', '.join(COLUMNS)}, or 'all'")
    return names


def build_columns(stored: dict[str, np.ndarray], names: tuple[str, ...] = DEFAULT_COLUMNS
                  ) -> dict[str, np.ndarray]:
    """The requested columns that this experiment has (an outlet pressure may be absent)."""
    out = {}
    for name in names:
        _unit, source, factor = COLUMNS[name]
        if source in stored:
            values = stored[source]
            out[name] = values / factor if factor != 1.0 else values
    return out


def units_of(columns: dict[str, np.ndarray]) -> dict[str, str]:
    return {name: COLUMNS[name][0] for name in columns}


def csv_rows(columns: dict[str, np.ndarray]) -> bytes:
    """CSV lines (no header) for equal-length columns: NaN cells empty, integer columns as
    integers, floats as the shortest text that reads back to the same double."""
    values = list(columns.values())
    if not values or values[0].size == 0:
        return b""
    # Runs of neighbouring integer or float columns, each written as one 2-D array.
    segments: list[list[np.ndarray]] = []
    for v in values:
        integer = np.issubdtype(v.dtype, np.integer)
        if segments and np.issubdtype(segments[-1][0].dtype, np.integer) == integer:
            segments[-1].append(v)
        else:
            segments.append([v])
    texts = []
    for seg in segments:
        kind = np.int64 if np.issubdtype(seg[0].dtype, np.integer) else np.float64
        table = np.column_stack([np.asarray(v, dtype=kind) for v in seg])
        texts.append(orjson.dumps(table, option=orjson.OPT_SERIALIZE_NUMPY))
    return rows_side_by_side(texts)


def to_csv(columns: dict[str, np.ndarray]) -> str:
    """CSV with a header row; NaN cells are left empty; integers written as integers."""
    return ",".join(columns) + "\n" + csv_rows(columns).decode()
