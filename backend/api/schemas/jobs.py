"""Job resource."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict


class JobOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    kind: str
    status: str
    progress: float
    progress_message: str
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    heartbeat_at: datetime | None
    error: str | None
    cancel_requested: bool
    deliveries: int
    experiment_id: int | None
    parameters: dict[str, Any]
    provenance: dict[str, Any] | None
    owner_id: int | None
    result_url: str | None = None


class JobAccepted(BaseModel):
    job: JobOut
    job_url: str
