"""Spreadsheet uploads (.xlsx, .ods): one sheet as the same table a text export holds.

Read by python-calamine (a maintained binding of the Rust ``calamine`` reader: xlsx, xls and
ods in one library, and fast enough for a 100,000-row sheet in well under a second; no XML is
parsed here). The chosen sheet (the first, or the ``sheet`` field: a name, or a 1-based
number) is written out as tab-separated text, row for row from the sheet's first row, and
read by :func:`backend.ingest.parser.parse_log`: the metadata block, header and column rules
are exactly those of text files, and a ``line`` in an error is the sheet's row number.

Cells: numbers as Python writes them (full precision); dates and date-times stored as
spreadsheet dates become ISO timestamps (``2024-03-05 10:02:00``), so a date-time column
reads as clock time (a midnight date-time, which the reader returns as a date, is written as
one too when its column holds date-times); times of day become ``10:02:00``; empty cells
stay empty (a missing value); text is kept, tabs and line breaks inside a cell turned into
spaces.
"""

from __future__ import annotations

import io
import zipfile
from datetime import date, datetime, time, timedelta

from backend.ingest.errors import UNSUPPORTED_MEDIA, IngestError

ZIP_MAGIC = b"PK\x03\x04"
OLE_MAGIC = b"\xd0\xcf\x11\xe0\xa1\xb1\x1a\xe1"  # legacy .xls


def spreadsheet_kind(raw: bytes) -> str | None:
    """'xlsx', 'ods' or 'xls' from the bytes themselves (never the file name), else None."""
    if raw.startswith(OLE_MAGIC):
        return "xls"
    if not raw.startswith(ZIP_MAGIC):
        return None
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as archive:
            names = set(archive.namelist())
            if "mimetype" in names and b"opendocument.spreadsheet" in archive.read("mimetype"):
                return "ods"
            if "[Content_Types].xml" in names and any(n.startswith("xl/") for n in names):
                return "xlsx"
    except (zipfile.BadZipFile, OSError, KeyError):
        return None
    return None


def _cell_text(value: object) -> str:
    if value is None or value == "":
        return ""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        return repr(value) if value == value else ""
    if isinstance(value, int):
        return str(value)
    if isinstance(value, datetime):
        return value.isoformat(sep=" ", timespec="seconds" if not value.microsecond else "milliseconds")
    if isinstance(value, date):
        return value.isoformat()
    if isinstance(value, time):
        return value.isoformat(timespec="seconds")
    if isinstance(value, timedelta):
        return repr(value.total_seconds())
    return str(value).replace("\t", " ").replace("\r", " ").replace("\n", " ")


def _pick_sheet(workbook, sheet: str | None):  # noqa: ANN001, ANN202 - calamine types
    names = list(workbook.sheet_names)
    if not names:
        raise IngestError("the workbook has no sheet", field="file", expected="a sheet with the log")
    if sheet is None or not str(sheet).strip():
        return workbook.get_sheet_by_index(0), names[0]
    wanted = str(sheet).strip()
    if wanted in names:
        return workbook.get_sheet_by_name(wanted), wanted
    lowered = {n.lower(): n for n in names}
    if wanted.lower() in lowered:
        name = lowered[wanted.lower()]
        return workbook.get_sheet_by_name(name), name
    if wanted.isdigit() and 1 <= int(wanted) <= len(names):
        return workbook.get_sheet_by_index(int(wanted) - 1), names[int(wanted) - 1]
    raise IngestError(f"no sheet {wanted!r} in the workbook", field="sheet",
                      expected=f"a sheet name or number (1 to {len(names)}): {', '.join(names)}")


def sheet_as_text(raw: bytes, sheet: str | None = None) -> tuple[bytes, str, str]:
    """The chosen sheet as tab-separated UTF-8 text, with the format and the sheet's name."""
    kind = spreadsheet_kind(raw)
    if kind is None:
        raise IngestError("not a spreadsheet", field="file", expected="an .xlsx or .ods workbook")
    try:
        from python_calamine import CalamineWorkbook

        workbook = CalamineWorkbook.from_filelike(io.BytesIO(raw))
    except Exception as exc:  # noqa: BLE001 - the reader raises its own kinds for broken files
        raise IngestError(f"the {kind} workbook cannot be read: {exc}", field="file",
                          expected="an .xlsx or .ods file as saved by a spreadsheet program",
                          status_code=UNSUPPORTED_MEDIA) from None
    chosen, name = _pick_sheet(workbook, sheet)
    rows = chosen.to_python(skip_empty_area=False)
    # A date-time at midnight comes back as a date: in a column of date-times, write it as one.
    width = max((len(r) for r in rows), default=0)
    stamped = {j for r in rows for j, v in enumerate(r) if isinstance(v, datetime)}
    lines = []
    for row in rows:
        cells = [_cell_text(datetime.combine(v, time()) if j in stamped and type(v) is date else v)
                 for j, v in enumerate(row)]
        cells += [""] * (width - len(cells))
        lines.append("\t".join(cells))
    text = "\n".join(lines) + "\n"
    return text.encode("utf-8"), kind, name
