"""All configuration in one pydantic-settings class, read from the environment.

Embedded defaults (no services): a SQLite file and a filesystem Celery broker, both under
one data directory. Production and CI set ``DATABASE_URL`` and ``BROKER_URL`` to
PostgreSQL and Redis.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import Field, computed_field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_file=".env", env_file_encoding="utf-8", extra="ignore")

    data_dir: Path = Field(default=Path("var"), description="Root of every file the service writes")
    database_url: str | None = Field(
        default=None, description="SQLAlchemy URL; default: SQLite file under data_dir"
    )
    broker_url: str | None = Field(
        default=None, description="Celery broker URL; default: filesystem broker under data_dir"
    )
    max_upload_bytes: int = Field(
        default=50 * 1024 * 1024, gt=0, description="Largest accepted request body of an upload"
    )
    batch_max_files: int = Field(
        default=50, ge=1, description="Most files in one batch upload (POST /experiments/batch)")
    batch_max_bytes: int = Field(
        default=256 * 1024 * 1024, gt=0, description="Largest request body of a batch upload; "
        "each file in it is still held to max_upload_bytes")
    page_size_max: int = Field(default=200, gt=0)
    job_max_deliveries: int = Field(
        default=3, ge=1, description="A job delivered more often than this is marked failed"
    )
    job_visibility_timeout_s: int = Field(
        default=12 * 3600, gt=0, description="Redis redelivery timeout; longer than any job"
    )
    celery_queue: str = Field(default="slimtube", description="Queue the tasks are sent to")
    session_ttl_s: int = Field(default=12 * 3600, gt=0, description="Browser session lifetime")
    session_cookie_secure: bool = Field(
        default=True, description="Send the session cookie over HTTPS only (localhost counts)")
    login_max_failures: int = Field(
        default=5, ge=1, description="Failed sign-ins to one account (from anywhere) per window")
    login_max_failures_per_address: int = Field(
        default=30, ge=1, description="Failed sign-ins from one client address (any account) "
        "per window; a browser that signed in to the account before is let through")
    login_window_s: int = Field(default=300, gt=0)
    login_device_ttl_days: int = Field(
        default=180, gt=0, description="Lifetime of the known-device cookie a sign-in sets")
    personal_token_max_days: int = Field(default=365, gt=0)
    cors_origins: list[str] = Field(default_factory=list)
    api_threads: int = Field(
        default=10, ge=1, le=50, description="Threads per API process for blocking work "
        "(database queries); at most the connection pool's 40 + 10. Few threads keep the "
        "tail latency low (bench/bench_load.py: p99 at 200 req/s 212 ms with 40, 110 with 10)")
    # --- long jobs: heartbeats, stale-job detection ----------------------------------------
    job_heartbeat_s: float = Field(
        default=5.0, gt=0, description="How often a running job writes its heartbeat")
    job_stale_after_s: float = Field(
        default=60.0, gt=0, description="A running job silent this long is requeued")
    # --- pore-scale runs --------------------------------------------------------------------
    results_dir: Path | None = Field(
        default=None, description="Snapshots and checkpoints; default data_dir/results "
        "(a volume shared by every worker and the API)")
    sph_max_particles: int = Field(default=300_000, gt=0, description="Largest accepted run")
    sph_max_t_end_s: float = Field(default=120.0, gt=0, description="Longest simulated time")
    sph_max_particle_steps: float = Field(
        default=2.0e11, gt=0, description="Largest accepted particles x steps")
    sph_throughput: float = Field(
        default=7.0e5, gt=0, description="Particle-steps/s assumed for estimates until runs "
        "on this installation have measured it")
    sph3d_throughput: float = Field(
        default=3.0e5, gt=0, description="Particle-steps/s per thread assumed for 3-D runs' "
        "estimates until 3-D runs on this installation have measured it")
    sph_threads: int = Field(default=1, ge=1, description="numba threads per run")
    sph_checkpoint_every_s: float = Field(
        default=180.0, gt=0, description="Wall time between checkpoints of a run")
    sph_progress_every_s: float = Field(
        default=1.0, gt=0, description="Wall time between progress writes of a run")
    sph_series_flush_s: float = Field(
        default=10.0, gt=0, description="Wall time between writes of a running run's series")
    sph_time_limit_factor: float = Field(
        default=4.0, ge=1, description="Soft time limit = this x the estimate (+ allowance)")
    sph_time_limit_min_s: float = Field(
        default=600.0, gt=0, description="Soft time limit floor (compilation, slow machines)")
    sweep_max_points: int = Field(default=64, ge=1, description="Largest accepted sweep")
    # --- per-user limits on queued + running work (admins may set other ones per user) ----
    user_max_active_runs: int = Field(
        default=16, ge=0, description="Pore-scale runs one user may have queued or running")
    user_max_active_run_hours: float = Field(
        default=200.0, ge=0, description="Estimated CPU-hours of one user's queued and "
        "running pore-scale runs (the largest accepted run is about 52 h)")
    user_max_active_jobs: int = Field(
        default=50, ge=0, description="Fits, comparisons and joint fits one user may have "
        "queued or running")

    @computed_field  # type: ignore[prop-decorator]
    @property
    def sqlalchemy_url(self) -> str:
        if self.database_url:
            return _normalise_postgres_driver(self.database_url)
        return f"sqlite:///{(self.data_dir / 'slimtube.sqlite3').resolve()}"

    @computed_field  # type: ignore[prop-decorator]
    @property
    def celery_broker_url(self) -> str:
        return self.broker_url or "filesystem://"

    @property
    def results_path(self) -> Path:
        return (self.results_dir or self.data_dir / "results").resolve()

    @property
    def broker_folder(self) -> Path:
        return (self.data_dir / "broker").resolve()

    @property
    def uses_filesystem_broker(self) -> bool:
        return self.celery_broker_url.startswith("filesystem://")


def _normalise_postgres_driver(url: str) -> str:
    """Use psycopg 3 for bare ``postgresql://`` URLs (SQLAlchemy would pick psycopg2)."""
    for prefix in ("postgresql://", "postgres://"):
        if url.startswith(prefix):
            return "postgresql+psycopg://" + url[len(prefix):]
    return url


@lru_cache
def get_settings() -> Settings:
    return Settings()
