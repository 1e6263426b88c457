"""The database failing under an upload: the client is told (503), nothing is half-stored,
and what was committed before survives a restart. Runs on the real PostgreSQL."""

from __future__ import annotations

import hashlib
import json
import subprocess
import threading
import time
from pathlib import Path

import psycopg
import pytest
from sqlalchemy import func, select

from backend.db.tables import Experiment, RawFile, SeriesArray
from tests.synthetic import metadata_for, slim_tube_log

pytestmark = pytest.mark.integration


def _upload(client, seed: int, name: str):
    raw, truth = slim_tube_log(n_points=200, seed=seed)
    response = client.post("/api/v1/experiments", files={"file": ("log.csv", raw)},
                           data={"metadata": json.dumps(metadata_for(truth, name))})
    return response, raw


def _counts(db_session) -> tuple[int, int, int]:
    counts = tuple(db_session.scalar(select(func.count()).select_from(m))
                   for m in (Experiment, RawFile, SeriesArray))
    db_session.rollback()  # end the read transaction: it would hold locks the test takes
    return counts


def test_connection_lost_in_the_middle_of_an_upload(client, db_session, settings,
                                                     real_services) -> None:
    url = settings.sqlalchemy_url.replace("postgresql+psycopg://", "postgresql://")
    database = url.rsplit("/", 1)[1]
    before = _counts(db_session)
    result: dict = {}
    with psycopg.connect(url, autocommit=False) as locker:
        # Hold the series table so the upload blocks after inserting its experiment row...
        locker.execute("SET lock_timeout = '20s'")
        locker.execute("LOCK TABLE series_arrays IN ACCESS EXCLUSIVE MODE")
        worker = threading.Thread(target=lambda: result.update(
            response=_upload(client, 1, "cut off")[0]))
        worker.start()
        with psycopg.connect(url, autocommit=True) as admin:
            deadline = time.monotonic() + 20
            while True:
                blocked = admin.execute(
                    "SELECT pid FROM pg_stat_activity WHERE datname = %s AND wait_event_type = "
                    "'Lock' AND query ILIKE 'INSERT INTO series_arrays%%'", (database,)).fetchall()
                if blocked:
                    break
                assert time.monotonic() < deadline, "the upload never reached the series insert"
                time.sleep(0.05)
            # ...then kill its connection, as a crash or restart of the server would.
            admin.execute("SELECT pg_terminate_backend(%s)", (blocked[0][0],))
        locker.rollback()
    worker.join(timeout=30)
    response = result["response"]
    assert response.status_code == 503, response.text
    assert "database is unavailable" in response.json()["detail"]
    assert _counts(db_session) == before  # the experiment row went with its transaction
    again, _ = _upload(client, 1, "cut off")
    assert again.status_code == 201, again.text  # same upload, now stored in full


def test_committed_upload_survives_a_database_restart(client, db_session, real_services) -> None:
    first, raw = _upload(client, 2, "before restart")
    assert first.status_code == 201
    experiment = first.json()
    series_before = client.get(experiment["permeability_url"]).json()["data"]
    cluster = sorted(Path("/etc/postgresql").iterdir())[0].name
    subprocess.run(["pg_ctlcluster", "--skip-systemctl-redirect", cluster, "main", "restart"],
                   check=True, timeout=120)
    # Pooled connections died with the server; the pool replaces them (pre-ping).
    after = client.get(f"/api/v1/experiments/{experiment['id']}")
    assert after.status_code == 200
    assert after.json()["raw_sha256"] == hashlib.sha256(raw).hexdigest()
    assert client.get(experiment["permeability_url"]).json()["data"] == series_before
    assert client.get(f"/api/v1/experiments/{experiment['id']}/raw").content == raw
    second, _ = _upload(client, 3, "after restart")
    assert second.status_code == 201
