"""Slim-tube asphaltene service: FastAPI app, database, log ingestion."""

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("slimtube")
except _metadata.PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+source"
