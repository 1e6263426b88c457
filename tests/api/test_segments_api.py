"""Several rates in one log through the API: segments returned, fits restricted to one."""

from __future__ import annotations

import json

import numpy as np
import pytest

from backend.db.tables import Job
from worker.tasks import Curve


def _two_rate_log() -> bytes:
    lines = ["Time (min),dP (psi),Rate (cc/min)"]
    for i in range(60):
        rate = 1.0 if i < 30 else 2.0
        # K steady in the first segment and the second's first 3 points (its baseline), then
        # falling linearly to 60 %.
        impairment = 1.0 if i < 33 else 1.0 / (1.0 - 0.4 * (i - 32) / 27)
        lines.append(f"{2 * i},{10 * rate * impairment:.6f},{rate}")
    return ("\n".join(lines) + "\n").encode()


@pytest.fixture
def experiment(client) -> dict:
    response = client.post("/api/v1/experiments", files={"file": ("steps.csv", _two_rate_log())},
                           data={"metadata": json.dumps({"name": "two rates", "viscosity_pa_s": 1e-3})})
    assert response.status_code == 201, response.text
    return response.json()


def test_segments_are_returned_with_own_k0(client, experiment) -> None:
    segments = experiment["segments"]
    assert [(s["start"], s["stop"]) for s in segments] == [(0, 30), (30, 60)]
    assert [s["rate_cm3_h"] for s in segments] == pytest.approx([60, 120])
    assert segments[1]["final_k_over_k0"] == pytest.approx(0.6, rel=1e-5)
    assert segments[1]["pvi_start"] > segments[0]["pvi_end"] > 0
    series = client.get(experiment["permeability_url"],
                        params={"columns": "segment,k_over_k0_segment,pvi"}).json()
    assert series["data"]["segment"] == [0] * 30 + [1] * 30
    assert series["data"]["k_over_k0_segment"][30] == pytest.approx(1.0)
    assert np.all(np.diff(series["data"]["pvi"]) > 0)


def test_fit_restricted_to_a_segment(client, experiment, idle_queue, db_session) -> None:
    eid = experiment["id"]
    refused = client.post(f"/api/v1/experiments/{eid}/fits", json={"model": "slim_tube", "segment": 2})
    assert refused.status_code == 422 and refused.json()["detail"]["field"] == "segment"
    assert "2 segments" in refused.json()["detail"]["message"]
    accepted = client.post(f"/api/v1/experiments/{eid}/fits", json={"model": "slim_tube", "segment": 1})
    assert accepted.status_code == 202, accepted.text
    job = db_session.get(Job, accepted.json()["job"]["id"])
    assert job.parameters["segment"] == 1
    # What the worker will fit: the segment's 30 points, time from the segment start, its own K0.
    curve = Curve(db_session, eid, "time", segment=1)
    assert curve.x.size == 30 and curve.x[0] == 0.0 and curve.x_offset == 60 * 60.0
    assert curve.y[0] == pytest.approx(1.0) and curve.y[-1] == pytest.approx(0.6, rel=1e-5)
    assert curve.conditions["rate_m3_s"] == pytest.approx(2e-6 / 60)
    pvi_curve = Curve(db_session, eid, "pvi", segment=0)
    assert pvi_curve.x.size == 30 and pvi_curve.transit_time == 1.0
