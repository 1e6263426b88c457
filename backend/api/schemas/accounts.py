"""Users, sign-in and API tokens."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, ConfigDict, Field

from backend.db.tables import Role
from backend.specs.text import Line


class UserOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    email: str
    full_name: str
    role: Role
    is_active: bool
    created_at: datetime
    max_active_runs: int | None = Field(
        default=None, description="Limit on queued + running runs set for this user "
        "(null: the installation's default)")
    max_active_run_hours: float | None = Field(
        default=None, description="Limit on the estimated CPU-hours of queued + running runs")
    max_active_jobs: int | None = Field(
        default=None, description="Limit on queued + running fits, comparisons, joint fits")


class UserCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    email: Line = Field(min_length=3, max_length=320)
    password: str = Field(min_length=12, max_length=1024)
    role: Role = Role.viewer
    full_name: Line = Field(default="", max_length=200)


class UserUpdate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    role: Role | None = None
    is_active: bool | None = None
    full_name: Line | None = Field(default=None, max_length=200)
    max_active_runs: int | None = Field(
        default=None, ge=0, le=100_000, strict=True, description="Set this user's limit; "
        "null: back to the installation's default")
    max_active_run_hours: float | None = Field(default=None, ge=0, le=1e7, strict=True)
    max_active_jobs: int | None = Field(default=None, ge=0, le=100_000, strict=True)


class LoginRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    email: Line = Field(min_length=1, max_length=320)
    password: str = Field(min_length=1, max_length=1024)


class SessionOut(BaseModel):
    user: UserOut
    expires_at: datetime


class TokenCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: Line = Field(min_length=1, max_length=100, description="What the token is for")
    expires_in_days: int = Field(default=90, ge=1, le=3650)


class TokenOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    prefix: str = Field(description="First characters of the secret, to recognise it")
    created_at: datetime
    expires_at: datetime | None
    last_used_at: datetime | None
    revoked_at: datetime | None


class TokenCreated(TokenOut):
    token: str = Field(description="The secret: shown this once, store it safely")
