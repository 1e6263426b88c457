"""Experiment resource."""

from __future__ import annotations

from datetime import date, datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class AuditEntry(BaseModel):
    """One recorded change: who, when, what (each changed field, old and new), why."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    at: datetime
    user_id: int | None
    user_email: str
    action: str = Field(description="'upload' or 'update_metadata'")
    changes: dict[str, Any] = Field(
        description="For update_metadata: requested (the body), metadata ({field: {old, new}} "
        "of the metadata as used), k0_m2 and final_k_over_k0 (old, new), results_marked_stale")
    reason: str


class ExperimentPatch(BaseModel):
    """A correction of an experiment's metadata; the curve is derived again from the stored file."""

    model_config = ConfigDict(extra="forbid")

    metadata: dict[str, Any] = Field(
        min_length=1, max_length=50,
        description="Metadata fields to change, as at upload (SI names, e.g. viscosity_pa_s, "
        "rate_m3_s, tube_length_m, tube_inner_diameter_m, baseline_start_s, baseline_end_s); "
        "null removes a value given at upload",
        examples=[{"viscosity_pa_s": 0.0012, "baseline_end_s": 3600}])
    reason: str = Field("", max_length=2000, description="Why (kept in the audit list)")


class ExperimentOut(BaseModel):
    """An experiment's metadata and summary, without its per-point series."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    test_date: date | None
    temperature_c: float | None
    created_at: datetime
    raw_filename: str
    raw_sha256: str
    raw_size_bytes: int
    n_points: int
    k0_m2: float = Field(description="Baseline permeability K0, m2")
    k0_md: float = Field(description="Baseline permeability K0, mD")
    final_k_over_k0: float | None
    pvi_end: float | None = Field(description="Pore volumes injected at the last point")
    metadata: dict[str, Any] = Field(description="Test metadata as used, SI units")
    summary: dict[str, Any]
    parse: dict[str, Any] = Field(description="How the file was read: delimiter, columns, units")
    permeability_url: str
    owner_id: int | None = Field(description="User who uploaded it")
    segments: list[dict[str, Any]] = Field(
        default_factory=list,
        description="Constant-rate segments (rate steps): index, start/stop point index, n_points, "
        "t_start_s, t_end_s, pvi_start, pvi_end, rate_m3_s, rate_cm3_h, k0_m2, k0_md, k0_source, "
        "final_k_over_k0; a fit may be restricted to one with 'segment'")
    audit: list[AuditEntry] = Field(default_factory=list,
                                    description="Upload and every correction, oldest first")


class ExperimentListItem(BaseModel):
    """One row of the experiments list: what a lab table shows, without the full metadata."""

    id: int
    name: str
    test_date: date | None
    temperature_c: float | None
    created_at: datetime
    n_points: int
    k0_m2: float
    k0_md: float
    final_k_over_k0: float | None
    pvi_end: float | None
    mean_rate_m3_s: float | None = Field(description="Mean injection rate over the log, m3/s")
    owner_id: int | None
    url: str


class PermeabilitySeries(BaseModel):
    """Per-point derived series, column-wise; NaN (e.g. K where dP <= 0) is null."""

    experiment_id: int
    n_points: int
    columns: list[str]
    units: dict[str, str]
    flag_bits: dict[str, int]
    data: dict[str, list[float | None]]


class PreviewRows(BaseModel):
    """The first points of the derived series, column-wise, in the units named."""

    columns: list[str]
    units: dict[str, str]
    data: dict[str, list[float | None]]


class ExperimentPreview(BaseModel):
    """What an upload would store: how the file was read, the metadata as it would be used,
    the summary, warnings and the first rows; nothing is stored."""

    filename: str
    n_points: int
    k0_md: float = Field(description="Baseline permeability K0, mD")
    final_k_over_k0: float | None
    pvi_end: float | None
    metadata: dict[str, Any] = Field(description="Test metadata as it would be used, SI units")
    summary: dict[str, Any]
    parse: dict[str, Any] = Field(description="Delimiter, encoding, columns with their roles "
                                  "and detected units (and where each unit came from)")
    warnings: list[str]
    rows: PreviewRows
    existing_experiment_id: int | None = Field(
        description="The stored experiment that saving this file with this metadata would "
        "return instead of a copy, if any")
