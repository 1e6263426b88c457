"""CSV for spreadsheets, safe against formula injection in text cells.

A text cell that a spreadsheet would run as a formula (starting with ``=``, ``+``, ``-``,
``@``, tab or carriage return) is prefixed with a single quote. Numbers are written as
numbers, so a negative pressure stays ``-12.5``.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence

from fastapi import Response

from backend.api.content_disposition import attachment

FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def spreadsheet_safe(text: str) -> str:
    return "'" + text if text.startswith(FORMULA_STARTS) else text


def _cell(value: object) -> object:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return "" if isinstance(value, float) and not math.isfinite(value) else value
    return spreadsheet_safe(str(value))


def rows_to_csv(header: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([spreadsheet_safe(h) for h in header])
    for row in rows:
        writer.writerow([_cell(v) for v in row])
    return buffer.getvalue()


# An empty ci95 cell with ci95_*_bounded "false" is a profile interval open on that side (it runs
# to the parameter's bound); empty with no interval_method means no interval was reported.
PARAMETER_CSV_COLUMNS = ("name", "value", "stderr", "ci95_low", "ci95_high", "unit", "fixed",
                         "identifiable", "interval_method", "ci95_low_bounded", "ci95_high_bounded")


def parameters_csv(parameters: list[dict], extra: dict[str, object] | None = None) -> str:
    """A fit's parameter table as CSV, each row led by the ``extra`` columns."""
    extra = extra or {}
    header = (*extra, *PARAMETER_CSV_COLUMNS)
    return rows_to_csv(header, ([*extra.values(), *(p.get(c) for c in PARAMETER_CSV_COLUMNS)]
                                for p in parameters))


def csv_response(text: str, filename: str) -> Response:
    """A CSV download named ``filename``."""
    return Response(text, media_type="text/csv",
                    headers={"Content-Disposition": attachment(filename)})
