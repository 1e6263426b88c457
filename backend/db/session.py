"""Engine and session factory, one per process, built from the settings."""

from __future__ import annotations

import time
from collections.abc import AsyncIterator
from functools import lru_cache
from pathlib import Path

from sqlalchemy import Engine, create_engine, event, make_url
from sqlalchemy.exc import DisconnectionError
from sqlalchemy.orm import Session, sessionmaker
from sqlalchemy.pool import NullPool
from starlette.concurrency import run_in_threadpool

from backend.settings import Settings, get_settings


class DataDirError(RuntimeError):
    """The data directory is missing and cannot be made."""


def ensure_sqlite_folder(url: str) -> None:
    """Create the folder of a SQLite file database (a fresh ``DATA_DIR``), or say why not."""
    if not url.startswith("sqlite"):
        return
    database = make_url(url).database
    if not database or database == ":memory:":
        return
    folder = Path(database).parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DataDirError(f"the database folder {folder} (DATA_DIR) does not exist and "
                           f"cannot be created: {exc.strerror}; create it or set DATA_DIR "
                           "to a writable folder") from None


def make_engine(url: str, *, pooled: bool = True) -> Engine:
    """The engine for ``url``; ``pooled=False`` opens a connection per use (for a long-lived
    thread in a process that forks, which must not hand pooled connections to children)."""
    extra = {} if pooled else {"poolclass": NullPool}
    if url.startswith("sqlite"):
        ensure_sqlite_folder(url)
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30},
                               **extra)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn, _record) -> None:  # noqa: ANN001
            # WAL lets the API read while the worker writes; foreign keys enable cascades.
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()

        return engine
    # A connection per request thread (AnyIO runs up to 40 at once): connections beyond
    # pool_size are opened and closed for every request, which costs more than the query.
    if not pooled:
        return create_engine(url, **extra)
    engine = create_engine(url, pool_size=40, max_overflow=10)
    _ping_idle_connections(engine)
    return engine


#: A pooled connection idle longer than this is checked with ``SELECT 1`` before use, so the
#: first request after a database restart reconnects instead of failing; a busy pool skips
#: the round trip that ``pool_pre_ping`` would add to every request.
IDLE_PING_S = 1.0


def _ping_idle_connections(engine: Engine) -> None:
    @event.listens_for(engine, "checkin")
    def _checked_in(_dbapi_conn, record) -> None:  # noqa: ANN001
        record.info["checked_in_at"] = time.monotonic()

    @event.listens_for(engine, "checkout")
    def _checked_out(dbapi_conn, record, _proxy) -> None:  # noqa: ANN001
        last = record.info.get("checked_in_at")
        if last is None or time.monotonic() - last < IDLE_PING_S:
            return
        try:
            cursor = dbapi_conn.cursor()
            cursor.execute("SELECT 1")
            cursor.close()
            dbapi_conn.rollback()
        except Exception as exc:  # the pool discards this connection and opens a new one
            raise DisconnectionError() from exc


@lru_cache
def engine_for(url: str) -> Engine:
    return make_engine(url)


def session_factory(settings: Settings | None = None) -> sessionmaker[Session]:
    settings = settings or get_settings()
    return sessionmaker(bind=engine_for(settings.sqlalchemy_url), expire_on_commit=False)


async def get_session() -> AsyncIterator[Session]:
    """A request's session. Made on the event loop (no I/O until first use); closed in the
    thread pool, since closing returns the connection with a rollback."""
    session = session_factory()()
    try:
        yield session
    finally:
        await run_in_threadpool(session.close)
