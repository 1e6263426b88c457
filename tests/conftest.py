"""Test configuration: one throw-away database and data directory per test session.

The database is the one ``DATABASE_URL`` names (CI: the local PostgreSQL, in a fresh
database created here and dropped afterwards), else a SQLite file. The broker is
``BROKER_URL`` (CI: Redis) else a filesystem broker under the temporary data directory.
Tasks go to a queue unique to this session, so no other worker can take them.
"""

from __future__ import annotations

import os
import tempfile
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.services import create_postgres_database, delete_redis_keys, drop_postgres_database

REPO_ROOT = Path(__file__).resolve().parent.parent
SHARED = REPO_ROOT.parent / "shared"
EXAMPLES = REPO_ROOT / "examples"

_session_tag = uuid.uuid4().hex[:10]
_data_dir = Path(tempfile.mkdtemp(prefix=f"slimtube-test-{_session_tag}-"))
_admin_url = os.environ.get("DATABASE_URL")
_test_db_url: str | None = None
if _admin_url and _admin_url.startswith(("postgresql", "postgres")):
    _test_db_url = create_postgres_database(_admin_url, f"slimtube_test_{_session_tag}")
    os.environ["DATABASE_URL"] = _test_db_url
else:
    os.environ.pop("DATABASE_URL", None)
os.environ["DATA_DIR"] = str(_data_dir)
os.environ["CELERY_QUEUE"] = f"slimtube-test-{_session_tag}"

from backend.db.migrate import upgrade  # noqa: E402  (after the environment is set)
from backend.settings import get_settings  # noqa: E402

get_settings.cache_clear()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    from backend.db.session import engine_for

    engine_for.cache_clear()
    if _test_db_url and _admin_url:
        drop_postgres_database(_admin_url, _test_db_url)
    broker = get_settings().celery_broker_url
    if broker.startswith("redis"):
        delete_redis_keys(broker, f"*slimtube-test-{_session_tag}*")


@pytest.fixture(scope="session")
def settings():
    return get_settings()


@pytest.fixture(scope="session")
def migrated(settings) -> str:
    upgrade(settings.sqlalchemy_url)
    return settings.sqlalchemy_url


@pytest.fixture
def db_session(migrated) -> Iterator:
    from backend.db.session import session_factory

    with session_factory()() as session:
        yield session


@pytest.fixture(autouse=True)
def _clean_tables(request: pytest.FixtureRequest) -> Iterator[None]:
    yield
    if "migrated" not in request.fixturenames:
        return
    from sqlalchemy import delete

    from backend.db.models import Base
    from backend.db.session import session_factory

    with session_factory()() as session:
        for table in reversed(Base.metadata.sorted_tables):
            session.execute(delete(table))
        session.commit()


@pytest.fixture
def client(migrated) -> Iterator:
    from fastapi.testclient import TestClient

    from backend.main import create_app

    with TestClient(create_app()) as test_client:
        yield test_client


@pytest.fixture(scope="session")
def examples_dir() -> Path:
    return EXAMPLES


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    return SHARED
