"""A live service for benchmarks: its own database and queue, a staff token, uvicorn and
Celery worker processes; everything removed again afterwards.

SQLite and the filesystem broker in a temporary directory by default; PostgreSQL and Redis
when ``DATABASE_URL`` and ``BROKER_URL`` are set (a database of its own is created).
"""

from __future__ import annotations

import os
import sys
import tempfile
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from tests.services import (  # noqa: E402
    ApiServer,
    WorkerProcess,
    create_postgres_database,
    delete_redis_keys,
    drop_postgres_database,
    run_cli,
)


@dataclass(frozen=True)
class LiveService:
    base: str        # .../api/v1
    token: str       # a staff user's personal token
    env: dict[str, str]
    data_dir: Path

    def describe(self) -> str:
        return (f"database: {self.env.get('DATABASE_URL', 'SQLite (embedded)').split('@')[-1]}; "
                f"broker: {self.env.get('BROKER_URL', 'filesystem (embedded)')}")


@contextmanager
def live_service(name: str, *, workers: int = 1, api_workers: int = 1,
                 extra_env: dict[str, str] | None = None) -> Iterator[LiveService]:
    tag = uuid.uuid4().hex[:8]
    data_dir = Path(tempfile.mkdtemp(prefix=f"slimtube-{name}-"))
    env = dict(os.environ, DATA_DIR=str(data_dir), CELERY_QUEUE=f"{name}-{tag}",
               **(extra_env or {}))
    admin_url = os.environ.get("DATABASE_URL")
    if admin_url:
        env["DATABASE_URL"] = create_postgres_database(admin_url, f"slimtube_{name}_{tag}")
    run_cli(env, "users", "create", "--email", f"{name}@lab.example", "--role", "staff",
            "--password-stdin", stdin="benchmarking-passphrase\n")
    token = run_cli(env, "tokens", "create", "--email", f"{name}@lab.example",
                    "--name", name).strip()
    api = ApiServer(env, data_dir / "api.log", workers=api_workers)
    processes = [WorkerProcess(data_dir / f"worker{k}.log", f"{name}{k}@%h", env=env)
                 for k in range(workers)]
    try:
        for process in processes:
            process.wait_ready()
        yield LiveService(f"{api.base_url}/api/v1", token, env, data_dir)
    finally:
        api.stop()
        for process in processes:
            process.stop()
        if admin_url:
            drop_postgres_database(admin_url, env["DATABASE_URL"])
        if env.get("BROKER_URL", "").startswith("redis"):
            delete_redis_keys(env["BROKER_URL"], f"*{name}-{tag}*")
