"""Backup while uploads go on, restore into a fresh data directory (or a new PostgreSQL
database), and every experiment, fit and run is there (issue 15, item 10)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import uuid
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, func, select
from sqlalchemy.orm import Session

from backend.db.tables import Experiment, FitResult, Job, SeriesArray, Simulation
from tests.conftest import REPO_ROOT
from tests.services import create_postgres_database, drop_postgres_database
from tests.synthetic import metadata_for, slim_tube_log

SMALL = {"geometry": "array", "nx": 1, "ny": 1, "dx": 1.25e-5, "t_end": 2e-3}


def _cli(env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "backend", *args], env=env, text=True,
                          capture_output=True, cwd=REPO_ROOT, timeout=300)


def _upload(client: TestClient, k: int) -> int:
    raw, truth = slim_tube_log(n_points=60, seed=k, noise=0.001)
    response = client.post("/api/v1/experiments", files={"file": (f"run-{k}.csv", raw)},
                           data={"metadata": json.dumps(metadata_for(truth, f"load {k}"))})
    assert response.status_code == 201, response.text
    return response.json()["id"]


@pytest.fixture
def restore_target(settings, tmp_path):
    """The environment of a fresh installation: new DATA_DIR, and a new database on PG."""
    env = dict(os.environ, DATA_DIR=str(tmp_path / "restored"),
               CELERY_QUEUE=f"{settings.celery_queue}-restored-idle")
    env.pop("RESULTS_DIR", None)
    pg_url = None
    if settings.sqlalchemy_url.startswith("postgresql"):
        pg_url = create_postgres_database(settings.sqlalchemy_url,
                                          f"slimtube_restore_{uuid.uuid4().hex[:8]}")
        env["DATABASE_URL"] = pg_url
    else:
        env.pop("DATABASE_URL", None)
    yield env
    if pg_url:
        drop_postgres_database(settings.sqlalchemy_url, pg_url)


def test_backup_under_upload_load_restores_everything(app, client, settings, db_session,
                                                      idle_queue, restore_target,
                                                      tmp_path) -> None:
    before = [_upload(client, k) for k in range(3)]
    # a finished fit (as a worker stores it) and a queued run with a results file
    job = Job(kind="fit", status="succeeded", parameters={}, experiment_id=before[0],
              progress=1.0, progress_message="done", task_name="worker.tasks.run_fit")
    db_session.add(job)
    db_session.flush()
    db_session.add(FitResult(job_id=job.id, experiment_id=before[0], model="slim_tube",
                             x_variable="time", success=True, rmse=0.01, report={"ok": 1}))
    db_session.commit()
    run = client.post("/api/v1/simulations", json={"parameters": SMALL, "name": "kept"})
    assert run.status_code == 202, run.text
    sim = db_session.get(Simulation, run.json()["simulation"]["id"])
    result_file = settings.results_path / sim.results_path / "snapshot-0000.npz"
    result_file.parent.mkdir(parents=True, exist_ok=True)
    result_file.write_bytes(b"snapshot bytes")

    stop, during = threading.Event(), []

    def load() -> None:
        with TestClient(app, headers=client.headers) as uploader:
            k = 100
            while not stop.is_set():
                during.append(_upload(uploader, k))
                k += 1

    loader = threading.Thread(target=load)
    loader.start()
    try:
        while len(during) < 2:  # uploads are under way
            stop.wait(0.05)
        backup_env = dict(os.environ)
        backed = _cli(backup_env, "backup", "--output", str(tmp_path / "backup"))
    finally:
        stop.set()
        loader.join()
    assert backed.returncode == 0, backed.stderr
    assert len(during) >= 3  # uploads went on while the backup ran

    restored = _cli(restore_target, "restore", "--from", str(tmp_path / "backup"))
    assert restored.returncode == 0, restored.stderr + restored.stdout
    report = json.loads(restored.stdout.split(": ", 1)[1])
    assert report["revision"] is not None and report["requeued"] >= 1  # the queued run

    from backend.settings import Settings
    target = Settings(database_url=restore_target.get("DATABASE_URL"),
                      data_dir=Path(restore_target["DATA_DIR"]))
    engine = create_engine(target.sqlalchemy_url)
    try:
        with Session(engine) as session:
            ids = set(session.scalars(select(Experiment.id)))
            assert set(before) <= ids  # every experiment stored before the backup
            assert ids <= set(before) | set(during)
            for experiment_id in ids:  # each one whole: an upload is one transaction
                n = session.scalar(select(func.count()).select_from(SeriesArray).where(
                    SeriesArray.experiment_id == experiment_id))
                assert n >= 9, experiment_id
            original = db_session.scalars(select(Experiment).where(
                Experiment.id.in_(before))).all()
            for row in original:
                copy = session.get(Experiment, row.id)
                assert (copy.raw_sha256, copy.name, copy.n_points) == (
                    row.raw_sha256, row.name, row.n_points)
            fit = session.scalars(select(FitResult)).one()
            assert (fit.experiment_id, fit.model, fit.report) == (before[0], "slim_tube", {"ok": 1})
            copied = session.get(Simulation, sim.id)
            assert copied.name == "kept" and copied.results_path == sim.results_path
    finally:
        engine.dispose()
    copied_file = target.results_path / sim.results_path / "snapshot-0000.npz"
    assert copied_file.read_bytes() == b"snapshot bytes"

    # a second restore into the now-filled target is refused, naming why
    again = _cli(restore_target, "restore", "--from", str(tmp_path / "backup"))
    assert again.returncode == 2 and "already holds data" in again.stderr
