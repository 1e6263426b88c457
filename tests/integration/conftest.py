"""Integration tests need the real PostgreSQL and Redis, and start real worker processes."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.services import WorkerProcess, postgres_reachable, redis_reachable, require


@pytest.fixture(scope="session")
def real_services(settings) -> None:
    url = settings.sqlalchemy_url
    require(url.startswith("postgresql"),
            "integration tests run on PostgreSQL: set DATABASE_URL=postgresql://postgres@127.0.0.1:5432/test")
    require(postgres_reachable(url), f"PostgreSQL unreachable at {url}")
    broker = settings.celery_broker_url
    require(broker.startswith("redis"),
            "integration tests run on Redis: set BROKER_URL=redis://127.0.0.1:6379/0")
    require(redis_reachable(broker), f"Redis unreachable at {broker}")


@pytest.fixture(scope="session")
def worker(real_services, migrated, tmp_path_factory) -> Iterator[WorkerProcess]:
    process = WorkerProcess(tmp_path_factory.mktemp("worker") / "worker.log", "itest1@%h")
    try:
        process.wait_ready()
        yield process
    finally:
        process.stop()
