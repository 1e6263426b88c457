"""A live API server on a database of its own, with an admin token, for fuzzing."""

from __future__ import annotations

import hashlib
import os
import secrets
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.services import ApiServer, create_postgres_database, drop_postgres_database, run_cli

# Known before collection: schemathesis signs in cases it builds while collecting tests.
FUZZ_TOKEN = "stp_" + secrets.token_urlsafe(32)


def _store_token(env: dict[str, str], secret: str) -> None:
    """Give the fuzz admin this token (the CLI would make its own secret)."""
    from sqlalchemy import create_engine, select
    from sqlalchemy.orm import Session

    from backend.db.tables import ApiToken, User
    from backend.settings import Settings

    url = Settings(database_url=env.get("DATABASE_URL"), data_dir=env["DATA_DIR"]).sqlalchemy_url
    engine = create_engine(url)
    with Session(engine) as session:
        user = session.scalars(select(User)).one()
        session.add(ApiToken(user_id=user.id, kind="personal", name="fuzz", prefix=secret[:12],
                             secret_sha256=hashlib.sha256(secret.encode()).hexdigest()))
        session.commit()
    engine.dispose()


@dataclass(frozen=True)
class LiveService:
    base_url: str
    token: str
    log_path: Path

    @property
    def headers(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.token}"}


@pytest.fixture(scope="session")
def fuzz_service(settings, tmp_path_factory) -> Iterator[LiveService]:
    """Its own database, so fuzzed deletes and user changes cannot touch other tests."""
    folder = tmp_path_factory.mktemp("fuzz")
    # Limits on queued work out of the way, so the fuzzed submissions keep reaching the
    # parameter checks instead of a 429 once the first few are queued.
    env = dict(os.environ, DATA_DIR=str(folder),
               CELERY_QUEUE=f"{settings.celery_queue}-fuzz", USER_MAX_ACTIVE_RUNS="1000000",
               USER_MAX_ACTIVE_RUN_HOURS="1e9", USER_MAX_ACTIVE_JOBS="1000000")
    pg_url = None
    if settings.sqlalchemy_url.startswith("postgresql"):
        admin_url = settings.sqlalchemy_url
        pg_url = create_postgres_database(admin_url, f"slimtube_fuzz_{uuid.uuid4().hex[:8]}")
        env["DATABASE_URL"] = pg_url
    else:
        env.pop("DATABASE_URL", None)
    run_cli(env, "users", "create", "--email", "fuzz@lab.example", "--role", "admin",
            "--password-stdin", stdin="fuzzing-admin-passphrase\n")
    _store_token(env, FUZZ_TOKEN)
    server = ApiServer(env, folder / "api.log")
    try:
        yield LiveService(server.base_url, FUZZ_TOKEN, server.log_path)
    finally:
        server.stop()
        if pg_url:
            drop_postgres_database(settings.sqlalchemy_url, pg_url)
