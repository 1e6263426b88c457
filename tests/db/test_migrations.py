"""The Alembic migrations build the schema the models declare, on SQLite and PostgreSQL."""

from __future__ import annotations

import os
import uuid

from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import create_engine, inspect

from backend.db.migrate import downgrade, upgrade
from backend.db.tables import Base
from tests.services import (
    create_postgres_database,
    drop_postgres_database,
    postgres_reachable,
    require,
)

PG_ADMIN_URL = os.environ.get("TEST_POSTGRES_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test")


def _check_roundtrip(url: str) -> None:
    upgrade(url)
    engine = create_engine(url)
    with engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), Base.metadata)
        assert diff == [], f"models and migrations disagree: {diff}"
        assert set(inspect(conn).get_table_names()) >= {
            "experiments", "raw_files", "series_arrays", "jobs", "fit_results"}
    downgrade(url, "base")
    with engine.connect() as conn:
        assert set(inspect(conn).get_table_names()) <= {"alembic_version"}
    upgrade(url)
    engine.dispose()


def test_migrations_sqlite(tmp_path) -> None:
    _check_roundtrip(f"sqlite:///{tmp_path / 'm.sqlite3'}")


def test_migrations_postgresql() -> None:
    require(postgres_reachable(PG_ADMIN_URL), f"PostgreSQL unreachable at {PG_ADMIN_URL}")
    url = create_postgres_database(PG_ADMIN_URL, f"slimtube_migr_{uuid.uuid4().hex[:8]}")
    try:
        _check_roundtrip(url)
    finally:
        drop_postgres_database(PG_ADMIN_URL, url)
