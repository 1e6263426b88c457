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
    login_max_failures: int = Field(default=5, ge=1, description="Failed sign-ins per window")
    login_window_s: int = Field(default=300, gt=0)
    personal_token_max_days: int = Field(default=365, gt=0)
    cors_origins: list[str] = Field(default_factory=list)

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
