"""Fit, comparison and joint-fit results as the API returns them (their requests:
:mod:`backend.specs.fits`)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class FitOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    job_id: int
    experiment_id: int
    model: str
    x_variable: str
    success: bool
    rmse: float | None
    aic: float | None
    bic: float | None
    created_at: datetime
    report: dict[str, Any]
    owner_id: int | None
    stale: bool = Field(False, description="The experiment's curve was derived again after this "
                        "result (metadata corrected); kept for the record")
    stale_since: datetime | None = None


class ComparisonOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    job_id: int
    experiment_id: int
    best_model: str | None
    created_at: datetime
    report: dict[str, Any]
    owner_id: int | None
    stale: bool = Field(False, description="The experiment's curve was derived again after this "
                        "result (metadata corrected); kept for the record")
    stale_since: datetime | None = None


class JointFitOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    job_id: int
    model: str
    experiment_ids: list[int]
    success: bool
    created_at: datetime
    report: dict[str, Any]
    owner_id: int | None
    stale: bool = Field(False, description="The experiment's curve was derived again after this "
                        "result (metadata corrected); kept for the record")
    stale_since: datetime | None = None
