"""Per-user limits on queued and running work (issue 15, item 8): a clear 429 with the
figures, nothing stored, admins can raise a user's limits."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from backend.db.tables import Job, Sweep
from tests.synthetic import metadata_for, slim_tube_log

SMALL = {"geometry": "array", "nx": 1, "ny": 1, "dx": 1.25e-5, "t_end": 2e-3}


@pytest.fixture(autouse=True)
def _idle(idle_queue) -> None:
    """Nothing queued here may run."""


@pytest.fixture
def limited(app, accounts, admin_client):
    """staff2, with limits an admin sets; reset to the defaults afterwards."""
    staff2 = accounts["staff2"]

    def set_limits(**limits) -> dict:
        response = admin_client.patch(f"/api/v1/users/{staff2.id}", json=limits)
        assert response.status_code == 200, response.text
        return response.json()

    with TestClient(app, headers=staff2.headers) as client:
        yield client, set_limits
    set_limits(max_active_runs=None, max_active_run_hours=None, max_active_jobs=None)


def _run(client, mu: float):
    return client.post("/api/v1/simulations", json={"parameters": {**SMALL, "mu": mu}})


def test_run_count_limit(limited, db_session) -> None:
    client, set_limits = limited
    assert set_limits(max_active_runs=2)["max_active_runs"] == 2
    first, second = _run(client, 1e-3), _run(client, 2e-3)
    assert first.status_code == second.status_code == 202
    third = _run(client, 3e-3)
    assert third.status_code == 429, third.text
    detail = third.json()["detail"]
    assert detail["limit_name"] == "max_active_runs" and detail["limit"] == 2
    assert detail["active"] == 2 and "limit of 2" in detail["message"]
    assert db_session.scalar(select(func.count()).select_from(Job)) == 2  # nothing half-stored
    # the identical run is still returned (it costs nothing new)
    assert _run(client, 1e-3).status_code == 200
    # cancelling one frees its place
    run_id = first.json()["simulation"]["id"]
    assert client.post(f"/api/v1/simulations/{run_id}/cancel").status_code == 200
    assert _run(client, 3e-3).status_code == 202
    # an admin raises the limit
    set_limits(max_active_runs=5)
    assert _run(client, 4e-3).status_code == 202


def test_cpu_hours_limit_counts_a_whole_sweep(limited, db_session) -> None:
    client, set_limits = limited
    one = client.post("/api/v1/simulations/estimate", json={"parameters": SMALL}).json()
    hours = one["estimate"]["expected_minutes"] / 60
    set_limits(max_active_run_hours=hours * 3.5)
    sweep = client.post("/api/v1/sweeps", json={"base": SMALL, "vary": {
        "V_cr": [1e-4, 2e-4, 3e-4, 4e-4]}})
    assert sweep.status_code == 429, sweep.text
    detail = sweep.json()["detail"]
    assert detail["limit_name"] == "max_active_run_hours"
    assert detail["requested"] == pytest.approx(4 * hours, rel=1e-2)
    assert "CPU-hours" in detail["message"]
    assert db_session.scalar(select(func.count()).select_from(Sweep)) == 0
    assert db_session.scalar(select(func.count()).select_from(Job)) == 0
    three = client.post("/api/v1/sweeps", json={"base": SMALL, "vary": {
        "V_cr": [1e-4, 2e-4, 3e-4]}})
    assert three.status_code == 202, three.text
    assert _run(client, 5e-3).status_code == 429


def test_fit_job_limit(limited, accounts, admin_client) -> None:
    client, set_limits = limited
    raw, truth = slim_tube_log(n_points=40)
    experiment = admin_client.post("/api/v1/experiments", files={"file": ("l.csv", raw)},
                                   data={"metadata": json.dumps(metadata_for(truth))}).json()
    set_limits(max_active_jobs=1)
    url = f"/api/v1/experiments/{experiment['id']}/fits"
    assert client.post(url, json={"model": "slim_tube"}).status_code == 202
    refused = client.post(url, json={"model": "long_tube"})
    assert refused.status_code == 429 and refused.json()["detail"]["limit_name"] == "max_active_jobs"
    # another user is not affected by staff2's limit
    assert admin_client.post(url, json={"model": "long_tube"}).status_code == 202


def test_limits_are_admin_only_and_validated(limited, accounts, client) -> None:
    _client, set_limits = limited
    me = accounts["staff"].id
    assert client.patch(f"/api/v1/users/{me}", json={"max_active_runs": 999}).status_code == 403
    user = set_limits(max_active_runs=3, max_active_jobs=7)
    assert (user["max_active_runs"], user["max_active_jobs"]) == (3, 7)
    user = set_limits(max_active_runs=None)
    assert user["max_active_runs"] is None and user["max_active_jobs"] == 7
    assert user["role"] == "staff"  # untouched fields keep their value
