"""Consistent backups of a running service, and their restore into a fresh installation.

``python -m backend backup --output DIR`` writes, in this order:

1. the database: SQLite through its online backup API (one step, so the copy is one
   consistent snapshot while uploads and workers go on writing), PostgreSQL through
   ``pg_dump`` (one transaction's snapshot, custom format);
2. the results folder (run snapshots and checkpoints), copied after the database, so every
   file the backed-up database refers to was already written; files of runs still going may
   be newer than the database, which is harmless;
3. ``manifest.json``: when, from what, the schema revision and the row counts.

``python -m backend restore --from DIR`` loads it into the configured database and results
folder, which must be empty (a fresh ``DATA_DIR`` or a new PostgreSQL database) unless
``--force``; migrates it to the current schema; and publishes the jobs that were queued
(jobs that were running are requeued by a worker's watchdog, their heartbeats being stale).
"""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from sqlalchemy import create_engine, func, inspect, make_url, select, text

from backend.db.tables import Experiment, FitResult, Job, JobStatus, Simulation, User
from backend.settings import Settings

DATABASE_SQLITE = "database.sqlite3"
DATABASE_PGDUMP = "database.pgdump"
RESULTS = "results"
MANIFEST = "manifest.json"
COUNTED = {"users": User, "experiments": Experiment, "fits": FitResult, "runs": Simulation,
           "jobs": Job}


class BackupError(RuntimeError):
    """A backup or restore that cannot be done; the message says why and what to do."""


@dataclass(frozen=True)
class Manifest:
    created_at: str
    database: str
    revision: str | None
    counts: dict[str, int]

    @classmethod
    def read(cls, folder: Path) -> Manifest:
        try:
            return cls(**json.loads((folder / MANIFEST).read_text()))
        except (OSError, ValueError, TypeError) as exc:
            raise BackupError(f"{folder} is not a backup of this service ({MANIFEST}: {exc})"
                              ) from None


def _is_sqlite(url: str) -> bool:
    return url.startswith("sqlite")


def _sqlite_path(url: str) -> Path:
    return Path(make_url(url).database or "")


def _libpq(url: str) -> tuple[str, dict[str, str]]:
    """A libpq URL for pg_dump/pg_restore, the password passed in the environment."""
    parsed = make_url(url)
    env = dict(os.environ)
    if parsed.password:
        env["PGPASSWORD"] = str(parsed.password)
    plain = parsed.set(drivername="postgresql", password=None)
    return plain.render_as_string(hide_password=False), env


def _run(command: list[str], env: dict[str, str]) -> None:
    if shutil.which(command[0]) is None:
        raise BackupError(f"{command[0]} is not installed (the PostgreSQL client tools are "
                          "needed for a PostgreSQL database)")
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise BackupError(f"{command[0]} failed: {done.stderr.strip()[-2000:]}")


def counts_and_revision(url: str) -> tuple[dict[str, int], str | None]:
    engine = create_engine(url)
    try:
        with engine.connect() as conn:
            if not inspect(conn).has_table("users"):
                return {name: 0 for name in COUNTED}, None
            counts = {name: int(conn.scalar(select(func.count()).select_from(model)) or 0)
                      for name, model in COUNTED.items()}
            revision = conn.scalar(text("SELECT version_num FROM alembic_version"))
            return counts, revision
    finally:
        engine.dispose()


def backup(settings: Settings, output: Path) -> Manifest:
    """Back up the database, then the results folder, into ``output`` (new or empty)."""
    output = output.resolve()
    if output.exists() and any(output.iterdir()):
        raise BackupError(f"{output} is not empty; give a new folder for each backup")
    output.mkdir(parents=True, exist_ok=True)
    url = settings.sqlalchemy_url
    if _is_sqlite(url):
        source = _sqlite_path(url)
        if not source.is_file():
            raise BackupError(f"there is no database at {source} (DATA_DIR)")
        src = sqlite3.connect(f"file:{source}?mode=ro", uri=True, timeout=30)
        dst = sqlite3.connect(output / DATABASE_SQLITE)
        try:
            src.backup(dst)  # all pages in one step: one consistent snapshot
        finally:
            dst.close()
            src.close()
        counts, revision = counts_and_revision(f"sqlite:///{output / DATABASE_SQLITE}")
        kind = "sqlite"
    else:
        libpq, env = _libpq(url)
        # pg_dump reads in one transaction; the counts come from the dump, restored nowhere,
        # so they are taken just before: a lower bound of what the dump holds.
        counts, revision = counts_and_revision(url)
        _run(["pg_dump", "--format=custom", "--no-owner", "--file",
              str(output / DATABASE_PGDUMP), libpq], env)
        kind = "postgresql"
    results = settings.results_path
    if results.is_dir():
        shutil.copytree(results, output / RESULTS, ignore_dangling_symlinks=True,
                        copy_function=_copy_if_still_there)
    manifest = Manifest(created_at=datetime.now(timezone.utc).isoformat(), database=kind,
                        revision=revision, counts=counts)
    (output / MANIFEST).write_text(json.dumps(manifest.__dict__, indent=2) + "\n")
    return manifest


def _copy_if_still_there(src: str, dst: str) -> None:
    """Copy one results file; a temporary file a worker removed meanwhile is skipped."""
    try:
        shutil.copy2(src, dst)
    except FileNotFoundError:
        pass


def restore(settings: Settings, source: Path, *, force: bool = False,
            requeue: bool = True) -> dict[str, Any]:
    """Load the backup in ``source`` into the configured database and results folder."""
    from backend.db.migrate import upgrade
    from backend.db.session import ensure_sqlite_folder

    source = source.resolve()
    manifest = Manifest.read(source)
    url = settings.sqlalchemy_url
    ensure_sqlite_folder(url)
    existing, _ = counts_and_revision(url)
    if any(existing.values()) and not force:
        raise BackupError(f"the target database already holds data ({existing}); restore "
                          "into a fresh DATA_DIR or an empty database, or pass --force to "
                          "replace it")
    if _is_sqlite(url) != (manifest.database == "sqlite"):
        raise BackupError(f"the backup is of a {manifest.database} database; the target is "
                          f"{'SQLite' if _is_sqlite(url) else 'PostgreSQL'}")
    if _is_sqlite(url):
        target = _sqlite_path(url)
        for suffix in ("", "-wal", "-shm"):
            Path(f"{target}{suffix}").unlink(missing_ok=True)
        src = sqlite3.connect(source / DATABASE_SQLITE)
        dst = sqlite3.connect(target)
        try:
            src.backup(dst)
        finally:
            dst.close()
            src.close()
    else:
        libpq, env = _libpq(url)
        _run(["pg_restore", "--clean", "--if-exists", "--no-owner", "--single-transaction",
              "--dbname", libpq, str(source / DATABASE_PGDUMP)], env)
    upgrade(url)  # a backup of an older version is brought to the current schema
    if (source / RESULTS).is_dir():
        settings.results_path.mkdir(parents=True, exist_ok=True)
        shutil.copytree(source / RESULTS, settings.results_path, dirs_exist_ok=True)
    counts, revision = counts_and_revision(url)
    report: dict[str, Any] = {"counts": counts, "revision": revision,
                              "backup_created_at": manifest.created_at, "requeued": 0}
    if requeue:
        report.update(_requeue(url))
    return report


def _requeue(url: str) -> dict[str, Any]:
    """Publish the restored queued jobs again (their messages were in the old broker).

    A job whose message did survive is delivered twice; the second delivery finds it
    claimed and is dropped, so this is safe."""
    from sqlalchemy.orm import Session

    from backend.crud.jobs import publish

    engine = create_engine(url)
    try:
        with Session(engine) as session:
            queued = session.scalars(select(Job).where(
                Job.status == JobStatus.queued.value)).all()
            for k, job in enumerate(queued):
                try:
                    job.celery_task_id = publish(job)
                except Exception as exc:  # the broker is down: say so, keep the rest
                    session.commit()
                    return {"requeued": k, "requeue_error": f"{type(exc).__name__}: {exc}; run "
                            "`python -m backend restore --requeue-only` once the broker is up"}
            session.commit()
            return {"requeued": len(queued)}
    finally:
        engine.dispose()


def requeue_only(settings: Settings) -> dict[str, Any]:
    """Publish the queued jobs again (after a restore whose broker was down)."""
    return _requeue(settings.sqlalchemy_url)
