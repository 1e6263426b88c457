"""SQLAlchemy 2 tables (ORM classes): experiments (with raw file and series), jobs, fit results.

Long series are stored one row per named array (raw little-endian bytes), never one row
per point, so a 100,000-point log reads back in a few blob fetches.
"""

from __future__ import annotations

import enum
from datetime import date, datetime, timezone
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    Date,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
    Text,
    TypeDecorator,
    false,
)
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


def utcnow() -> datetime:
    return datetime.now(timezone.utc)


class UTCDateTime(TypeDecorator[datetime]):
    """Timezone-aware UTC on every backend: SQLite drops the offset, so restore it on load."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is not None and value.tzinfo is None:
            raise ValueError("naive datetime given; use timezone-aware UTC")
        return value.astimezone(timezone.utc) if value is not None else None

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is not None and value.tzinfo is None:
            return value.replace(tzinfo=timezone.utc)
        return value


class Base(DeclarativeBase):
    type_annotation_map = {dict[str, Any]: JSON, datetime: UTCDateTime}


class Role(str, enum.Enum):
    """Ordered roles: each includes the rights of those before it."""

    viewer = "viewer"
    staff = "staff"
    admin = "admin"

    @property
    def rank(self) -> int:
        return list(Role).index(self)


class User(Base):
    """A person who signs in; the password is stored only as an argon2 hash."""

    __tablename__ = "users"

    id: Mapped[int] = mapped_column(primary_key=True)
    email: Mapped[str] = mapped_column(String(320), unique=True)
    full_name: Mapped[str] = mapped_column(String(200), default="")
    role: Mapped[str] = mapped_column(String(16), default=Role.viewer.value)
    password_hash: Mapped[str] = mapped_column(String(255))
    is_active: Mapped[bool] = mapped_column(Boolean, default=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    # Limits on queued + running work set by an admin; None: the installation's default.
    max_active_runs: Mapped[int | None]
    max_active_run_hours: Mapped[float | None] = mapped_column(Float)
    max_active_jobs: Mapped[int | None]


class ApiToken(Base):
    """A bearer credential: a browser session (short-lived) or a personal API token.

    Only the SHA-256 of the secret is stored (the secret has 256 bits of entropy, so a plain
    hash is enough); the secret is shown once, when the token is made.
    """

    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(primary_key=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    kind: Mapped[str] = mapped_column(String(16))  # "session" or "personal"
    name: Mapped[str] = mapped_column(String(100), default="")
    prefix: Mapped[str] = mapped_column(String(16))
    secret_sha256: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    expires_at: Mapped[datetime | None]
    last_used_at: Mapped[datetime | None]
    revoked_at: Mapped[datetime | None]


class LoginFailure(Base):
    """One failed sign-in, kept for rate limiting across API processes."""

    __tablename__ = "login_failures"

    id: Mapped[int] = mapped_column(primary_key=True)
    email: Mapped[str] = mapped_column(String(320), index=True)
    client: Mapped[str] = mapped_column(String(64), index=True)
    at: Mapped[datetime] = mapped_column(default=utcnow, index=True)


class Experiment(Base):
    """One uploaded slim-tube flood test: metadata, summary and identity of its raw file."""

    __tablename__ = "experiments"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), index=True)
    test_date: Mapped[date | None] = mapped_column(Date, index=True)
    temperature_c: Mapped[float | None] = mapped_column(Float)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    # sha256 over the raw bytes and the canonical user metadata: the idempotency key.
    identity_sha256: Mapped[str] = mapped_column(String(64), unique=True)
    raw_sha256: Mapped[str] = mapped_column(String(64), index=True)
    raw_filename: Mapped[str] = mapped_column(String(255))
    raw_size_bytes: Mapped[int] = mapped_column(Integer)
    n_points: Mapped[int] = mapped_column(Integer)
    k0_m2: Mapped[float] = mapped_column(Float)
    final_k_over_k0: Mapped[float | None] = mapped_column(Float)
    pvi_end: Mapped[float | None] = mapped_column(Float)
    metadata_json: Mapped[dict[str, Any]] = mapped_column(JSON)
    user_metadata_json: Mapped[dict[str, Any]] = mapped_column(JSON)
    parse_json: Mapped[dict[str, Any]] = mapped_column(JSON)
    summary_json: Mapped[dict[str, Any]] = mapped_column(JSON)
    owner_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)

    raw_file: Mapped[RawFile] = relationship(
        back_populates="experiment", cascade="all, delete-orphan", lazy="raise"
    )
    series: Mapped[list[SeriesArray]] = relationship(
        back_populates="experiment", cascade="all, delete-orphan", lazy="raise"
    )


class ExperimentAudit(Base):
    """One recorded change to an experiment: who, when, what (old and new values), and why."""

    __tablename__ = "experiment_audit"

    id: Mapped[int] = mapped_column(primary_key=True)
    experiment_id: Mapped[int] = mapped_column(
        ForeignKey("experiments.id", ondelete="CASCADE"), index=True)
    at: Mapped[datetime] = mapped_column(default=utcnow)
    user_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    user_email: Mapped[str] = mapped_column(String(320), default="")
    action: Mapped[str] = mapped_column(String(32))
    # {field: {"old": value, "new": value}} for metadata; other actions say what they did
    changes: Mapped[dict[str, Any]] = mapped_column(JSON)
    reason: Mapped[str] = mapped_column(Text, default="")


class RawFile(Base):
    """The uploaded log kept byte for byte, apart from the experiment row so lists stay light."""

    __tablename__ = "raw_files"

    experiment_id: Mapped[int] = mapped_column(
        ForeignKey("experiments.id", ondelete="CASCADE"), primary_key=True
    )
    content_type: Mapped[str | None] = mapped_column(String(255))
    content: Mapped[bytes] = mapped_column(LargeBinary)

    experiment: Mapped[Experiment] = relationship(back_populates="raw_file")


class SeriesArray(Base):
    """One named per-point array of an experiment (``time_s``, ``k_m2``, ...)."""

    __tablename__ = "series_arrays"

    experiment_id: Mapped[int] = mapped_column(
        ForeignKey("experiments.id", ondelete="CASCADE"), primary_key=True
    )
    name: Mapped[str] = mapped_column(String(64), primary_key=True)
    dtype: Mapped[str] = mapped_column(String(16))
    length: Mapped[int] = mapped_column(Integer)
    data: Mapped[bytes] = mapped_column(LargeBinary)

    experiment: Mapped[Experiment] = relationship(back_populates="series")


class JobStatus(str, enum.Enum):
    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"

    @property
    def is_final(self) -> bool:
        return self in (JobStatus.succeeded, JobStatus.failed, JobStatus.cancelled)


class Job(Base):
    """A unit of queued work; the database, not the broker, is its source of truth."""

    __tablename__ = "jobs"

    id: Mapped[int] = mapped_column(primary_key=True)
    kind: Mapped[str] = mapped_column(String(32), index=True)
    status: Mapped[str] = mapped_column(String(16), index=True, default=JobStatus.queued.value)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    progress_message: Mapped[str] = mapped_column(String(500), default="")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]
    heartbeat_at: Mapped[datetime | None]
    error: Mapped[str | None] = mapped_column(Text)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    deliveries: Mapped[int] = mapped_column(Integer, default=0)
    celery_task_id: Mapped[str | None] = mapped_column(String(64))
    worker_hostname: Mapped[str | None] = mapped_column(String(255))
    experiment_id: Mapped[int | None] = mapped_column(
        ForeignKey("experiments.id", ondelete="CASCADE"), index=True
    )
    parameters: Mapped[dict[str, Any]] = mapped_column(JSON)
    provenance: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    owner_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)
    # What to publish again when the job's worker is lost (the watchdog requeues it).
    task_name: Mapped[str | None] = mapped_column(String(100))
    task_options: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    # Set by the delivery that runs the job; a delivery whose token was replaced stops.
    claim_token: Mapped[str | None] = mapped_column(String(32))

    fit_result: Mapped[FitResult | None] = relationship(
        back_populates="job", cascade="all, delete-orphan", lazy="raise"
    )


class FitResult(Base):
    """A model fitted to one experiment's K/K0 curve, with the full report as JSON."""

    __tablename__ = "fit_results"

    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), unique=True)
    experiment_id: Mapped[int] = mapped_column(
        ForeignKey("experiments.id", ondelete="CASCADE"), index=True
    )
    model: Mapped[str] = mapped_column(String(64), index=True)
    x_variable: Mapped[str] = mapped_column(String(16))
    success: Mapped[bool] = mapped_column(Boolean)
    rmse: Mapped[float | None] = mapped_column(Float)
    aic: Mapped[float | None] = mapped_column(Float)
    bic: Mapped[float | None] = mapped_column(Float)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    report: Mapped[dict[str, Any]] = mapped_column(JSON)
    owner_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)
    # Set when the experiment's curve was derived again after this result (kept, not deleted).
    stale: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false())
    stale_since: Mapped[datetime | None]

    job: Mapped[Job] = relationship(back_populates="fit_result")


class ModelComparison(Base):
    """Several models fitted to one experiment and ranked by AIC (one comparison job)."""

    __tablename__ = "model_comparisons"

    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), unique=True)
    experiment_id: Mapped[int] = mapped_column(
        ForeignKey("experiments.id", ondelete="CASCADE"), index=True)
    best_model: Mapped[str | None] = mapped_column(String(100))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    report: Mapped[dict[str, Any]] = mapped_column(JSON)
    owner_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)
    # Set when the experiment's curve was derived again after this result (kept, not deleted).
    stale: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false())
    stale_since: Mapped[datetime | None]


class JointFit(Base):
    """One model fitted to several experiments with shared parameters (one joint-fit job)."""

    __tablename__ = "joint_fits"

    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), unique=True)
    model: Mapped[str] = mapped_column(String(64), index=True)
    experiment_ids: Mapped[list[int]] = mapped_column(JSON)
    success: Mapped[bool] = mapped_column(Boolean)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    report: Mapped[dict[str, Any]] = mapped_column(JSON)
    owner_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)
    # Set when the experiment's curve was derived again after this result (kept, not deleted).
    stale: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false())
    stale_since: Mapped[datetime | None]


class Sweep(Base):
    """Pore-scale runs over a grid of one or two varied parameters, one job per point."""

    __tablename__ = "sweeps"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), default="")
    base_parameters: Mapped[dict[str, Any]] = mapped_column(JSON)
    # the groups every point starts from when the sweep varies dimensionless groups
    base_groups: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    varied: Mapped[dict[str, Any]] = mapped_column(JSON)  # {parameter or group: [values]}
    n_points: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    owner_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)


class Simulation(Base):
    """A pore-scale SPH run: its parameters, cost estimate, progress and results metadata.

    Status and error live on the job row; snapshots and checkpoints are files under the
    results directory, the series and the cell fit are stored here.
    """

    __tablename__ = "simulations"

    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), unique=True)
    name: Mapped[str] = mapped_column(String(200), default="", server_default="")
    notes: Mapped[str] = mapped_column(Text, default="", server_default="")
    parameters: Mapped[dict[str, Any]] = mapped_column(JSON)
    # the dimensionless groups the parameters were made from (None: given dimensionally)
    groups: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    # sha256 of the canonical parameters: identical requests find the existing run.
    parameters_sha256: Mapped[str] = mapped_column(String(64), index=True)
    estimate: Mapped[dict[str, Any]] = mapped_column(JSON)
    parent_id: Mapped[int | None] = mapped_column(
        ForeignKey("simulations.id", ondelete="SET NULL"), index=True)
    sweep_id: Mapped[int | None] = mapped_column(
        ForeignKey("sweeps.id", ondelete="CASCADE"), index=True)
    sweep_point: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    results_path: Mapped[str] = mapped_column(String(500))
    steps_done: Mapped[int] = mapped_column(Integer, default=0)
    n_steps: Mapped[int] = mapped_column(Integer)
    n_particles: Mapped[int] = mapped_column(Integer)
    simulated_time_s: Mapped[float | None] = mapped_column(Float)
    particle_steps_per_s: Mapped[float | None] = mapped_column(Float)
    checkpoint_step: Mapped[int | None] = mapped_column(Integer)
    resumed_from_steps: Mapped[list[int]] = mapped_column(JSON, default=list)
    summary: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    cell_fit: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    owner_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)

    job: Mapped[Job] = relationship(lazy="joined")


class SimulationSeries(Base):
    """One column of a run's time series (``t``, ``K_ratio``, ...), as one blob."""

    __tablename__ = "simulation_series"

    simulation_id: Mapped[int] = mapped_column(
        ForeignKey("simulations.id", ondelete="CASCADE"), primary_key=True)
    name: Mapped[str] = mapped_column(String(64), primary_key=True)
    dtype: Mapped[str] = mapped_column(String(16))
    length: Mapped[int] = mapped_column(Integer)
    data: Mapped[bytes] = mapped_column(LargeBinary)


class SimulationSnapshot(Base):
    """Where one particle snapshot of a run is, and what it shows."""

    __tablename__ = "simulation_snapshots"

    simulation_id: Mapped[int] = mapped_column(
        ForeignKey("simulations.id", ondelete="CASCADE"), primary_key=True)
    index: Mapped[int] = mapped_column(Integer, primary_key=True)
    t: Mapped[float] = mapped_column(Float)
    path: Mapped[str] = mapped_column(String(500))  # relative to the run's results folder
    n_particles: Mapped[int] = mapped_column(Integer)
    deposits: Mapped[int] = mapped_column(Integer)


class Calibration(Base):
    """The pore-scale deposition rule calibrated to one experiment's curve.

    A state machine advanced by ``worker.calibration_job.advance``: ``sweeping`` (the sweep's
    runs, some reused, are queued or running), ``confirming`` (the run at the calibrated
    groups), then ``succeeded``, ``failed`` (``error`` names the cause) or ``cancelled``.
    ``result`` and ``prediction`` are written only on success.
    """

    __tablename__ = "calibrations"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), default="")
    experiment_id: Mapped[int] = mapped_column(
        ForeignKey("experiments.id", ondelete="CASCADE"), index=True)
    owner_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)
    status: Mapped[str] = mapped_column(String(16), index=True)
    error: Mapped[str | None] = mapped_column(Text)
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    target: Mapped[dict[str, Any]] = mapped_column(JSON)
    # [{"values": {group: value}, "simulation_id": id, "reused": bool}]
    points: Mapped[list[dict[str, Any]]] = mapped_column(JSON)
    confirm_simulation_id: Mapped[int | None] = mapped_column(
        ForeignKey("simulations.id", ondelete="SET NULL"))
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    prediction: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[datetime | None]


class CalibrationPrediction(Base):
    """A calibration's groups carried to another injection rate: one pore-scale run and the
    up-scaled curve (21), beside a target experiment's measurement when one is given."""

    __tablename__ = "calibration_predictions"

    id: Mapped[int] = mapped_column(primary_key=True)
    calibration_id: Mapped[int] = mapped_column(
        ForeignKey("calibrations.id", ondelete="CASCADE"), index=True)
    experiment_id: Mapped[int | None] = mapped_column(
        ForeignKey("experiments.id", ondelete="SET NULL"))
    owner_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)
    rate_m3_s: Mapped[float] = mapped_column(Float)
    status: Mapped[str] = mapped_column(String(16), index=True)
    error: Mapped[str | None] = mapped_column(Text)
    groups: Mapped[dict[str, Any]] = mapped_column(JSON)
    simulation_id: Mapped[int | None] = mapped_column(
        ForeignKey("simulations.id", ondelete="SET NULL"))
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[datetime | None]
