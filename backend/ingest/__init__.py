"""Slim-tube pressure-log ingestion: decode, parse, convert to SI, validate metadata, derive Darcy K.

The API calls :func:`backend.ingest.pipeline.ingest`; it raises only
:class:`backend.ingest.errors.IngestError`, whose ``to_detail()`` is the JSON error body.
"""

from backend.ingest.darcy import (
    FLAG_BITS,
    FLAG_NAMES,
    LOGGING_GAP,
    MISSING_VALUE,
    NONPOSITIVE_DP,
    PRESSURE_OVER_LIMIT,
    RATE_CHANGE,
    SPIKE,
    DerivedSeries,
    DerivedSummary,
    derive,
)
from backend.ingest.errors import IngestError
from backend.ingest.metadata import ExperimentMetadata, build_metadata, metadata_from_header
from backend.ingest.parser import DetectedColumn, ParsedLog, parse_log
from backend.ingest.pipeline import IngestResult, ingest

__all__ = [
    "FLAG_BITS",
    "FLAG_NAMES",
    "LOGGING_GAP",
    "MISSING_VALUE",
    "NONPOSITIVE_DP",
    "PRESSURE_OVER_LIMIT",
    "RATE_CHANGE",
    "SPIKE",
    "DerivedSeries",
    "DerivedSummary",
    "DetectedColumn",
    "ExperimentMetadata",
    "IngestError",
    "IngestResult",
    "ParsedLog",
    "build_metadata",
    "derive",
    "ingest",
    "metadata_from_header",
    "parse_log",
]
