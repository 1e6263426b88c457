"""Batch upload: the answer, one entry per file in the order sent."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field


class BatchExperiment(BaseModel):
    """The experiment a batch file became (or, for a duplicate, the one already stored)."""

    id: int
    name: str
    url: str = Field(description="The experiment's API address")
    n_points: int
    k0_md: float = Field(description="Baseline permeability K0, mD")
    final_k_over_k0: float | None
    pvi_end: float | None
    summary: dict[str, Any]


class BatchItem(BaseModel):
    """One file's outcome: ``status`` is the status a single upload of it would get (201
    stored; 409 already stored, see ``detail.existing_experiment_id``; 413, 415, 422 refused;
    503 or 500 not stored because of the service). Exactly one of ``experiment`` (201) and
    ``detail`` (every other status) is set."""

    index: int = Field(description="0-based position of the file in the request")
    filename: str
    status: int = Field(examples=[201, 409, 422])
    experiment: BatchExperiment | None = None
    detail: dict[str, Any] | None = Field(
        None, description="As a single upload's error detail (message, field, line, column, "
        "expected), plus file (the file's name) and, for 409, existing_experiment_id")


class BatchResult(BaseModel):
    """Every file's outcome; the request itself succeeded even when some files did not."""

    n_files: int
    n_created: int
    n_duplicates: int
    n_failed: int = Field(description="Files refused or not stored (every status but 201 and 409)")
    items: list[BatchItem]
