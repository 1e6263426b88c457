"""The single entry point the API calls: bytes + user metadata -> validated, derived result."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from backend.ingest.darcy import DerivedSeries, DerivedSummary, derive
from backend.ingest.errors import IngestError
from backend.ingest.metadata import (
    ExperimentMetadata,
    build_metadata,
    match_header_key,
    metadata_from_header,
)
from backend.ingest.parser import ParsedLog, parse_log
from backend.ingest.spreadsheet import sheet_as_text, spreadsheet_kind

UNIT_HINTS = ("pressure_unit", "time_unit", "rate_unit", "date_order")


@dataclass
class IngestResult:
    """Everything an upload yields: metadata, SI arrays as parsed, derived series and summary."""

    metadata: ExperimentMetadata
    parsed: ParsedLog
    derived: DerivedSeries
    summary: DerivedSummary
    #: Fields taken from ``ingest``'s defaults because neither the user nor the file gave them.
    defaults_used: dict[str, Any] = field(default_factory=dict)


def ingest(raw: bytes, user_metadata: Mapping[str, Any], *, sheet: str | None = None,
           default_name: str | None = None) -> IngestResult:
    """Parse, validate and derive; raises IngestError only (its ``to_detail()`` is the API body).

    Unit hints and ``date_order`` are taken from the user's metadata first, then from the
    file's metadata block. A spreadsheet (.xlsx, .ods, recognised from its bytes) is read
    from ``sheet`` (name or 1-based number; the first by default) with the same rules.
    ``default_name`` names the test when neither the user's metadata nor the file's block
    does (a batch upload passes the file name); ``defaults_used`` then says so.
    """
    if not isinstance(user_metadata, Mapping):
        raise IngestError("metadata must be a JSON object", field="metadata", expected="an object of fields")
    hints = {k: str(user_metadata[k]) for k in UNIT_HINTS if user_metadata.get(k) is not None}
    kind = spreadsheet_kind(bytes(raw)) if isinstance(raw, (bytes, bytearray, memoryview)) else None
    if kind is not None:
        text, kind, sheet_name = sheet_as_text(bytes(raw), sheet)
        parsed = parse_log(text, units=hints)
        parsed.source_format, parsed.sheet, parsed.encoding = kind, sheet_name, kind
    else:
        if sheet is not None and str(sheet).strip():
            raise IngestError("a sheet was named but the file is not a spreadsheet", field="sheet",
                              expected="no sheet for a text log, or an .xlsx / .ods file")
        parsed = parse_log(raw, units=hints)
    header_fields = metadata_from_header(parsed.header, parsed.header_lines)
    field_lines: dict[str, int] = {}
    for key, line in parsed.header_lines.items():
        name = match_header_key(key)
        if name is not None:
            field_lines[name] = line
    defaults_used: dict[str, Any] = {}
    if default_name and user_metadata.get("name") is None and "name" not in header_fields:
        defaults_used["name"] = default_name
    meta = build_metadata(header_fields, {**user_metadata, **defaults_used}, field_lines=field_lines)
    derived = derive(parsed, meta)
    return IngestResult(metadata=meta, parsed=parsed, derived=derived, summary=derived.summary,
                        defaults_used=defaults_used)
