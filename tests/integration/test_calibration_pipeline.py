"""A calibration on the real parts (PostgreSQL, Redis, two Celery workers): a synthetic lab
curve made with (21) from known K_fin/K_init and tau, the deposition rule calibrated to it at
a coarse resolution, the confirming run within 0.05 of the target, a target the chart cannot
reach failed with the cause, and a prediction at another rate.

Coarse resolution, the cheapest that still calibrates (measured 2026-12-18, one thread on a
shared core): S/dx = 20, one cell, t_end 1 S/U, steady mode off; V_cr/U = 1.5, 2.25, 3.0 give
K_fin/K_init 0.717, 0.528, 0.366 from the fit of (15), about 30 s each. Between the points
the chart bends a little (slopes -0.252 and -0.216 per unit of V_cr/U), so the linear inverse
at 0.45 is off the chart by about 0.01 there; the tolerance 0.05 is the issue's, and it also
covers the run's own departure from the interpolated chart. (At S/dx = 20, two cells and
t_end 3 S/U, steady mode, as in the bench, the same test took 7.5 minutes here and the
confirming run's K_fin/K_init was 0.367 against a target of about 0.40.)
"""

from __future__ import annotations

import json
import os
import time
import uuid
from collections.abc import Iterator

import pytest

from tests.services import WorkerProcess
from tests.synthetic import metadata_for, slim_tube_log

pytestmark = pytest.mark.integration

BASE = {"S_over_dx": 20.0, "nx": 1, "t_end": 1.0, "stop_when_steady": False}
VALUES = [1.5, 2.25, 3.0]
TARGET_K = 0.45


#: Time limits of the runs (the API's for the sweep, the workers' for the confirming and
#: prediction runs): the default, a few times the run's expected duration, cut runs off on
#: this shared machine when other work at normal priority left them a fifth of a core.
TIME_LIMIT_MIN_S = 3600


@pytest.fixture
def queue(real_services, migrated, settings, monkeypatch, tmp_path) -> Iterator[dict]:
    """A queue of this test's own, consumed by the workers it starts (as in
    test_simulation_runs.py), with generous run time limits."""
    from backend import queue as queue_module

    name = f"{settings.celery_queue}-cal-{uuid.uuid4().hex[:8]}"
    monkeypatch.setattr(queue_module, "_client", queue_module.make_celery(
        settings.model_copy(update={"celery_queue": name})))
    monkeypatch.setattr(settings, "sph_time_limit_min_s", float(TIME_LIMIT_MIN_S))
    env = {**os.environ, "CELERY_QUEUE": name, "JOB_HEARTBEAT_S": "0.5",
           "JOB_STALE_AFTER_S": "30", "SPH_PROGRESS_EVERY_S": "0.5",
           "SPH_TIME_LIMIT_MIN_S": str(TIME_LIMIT_MIN_S)}
    workers: list[WorkerProcess] = []

    def start(node: str) -> WorkerProcess:
        process = WorkerProcess(tmp_path / f"{node}.log", f"{node}@%h", env=env)
        workers.append(process)
        process.wait_ready(timeout_s=600)   # a loaded machine starts a worker slowly
        return process

    yield {"start": start, "name": name}
    for process in workers:
        process.stop()


def _upload(client, k_fin: float, seed: int, name: str) -> tuple[dict, object]:
    raw, truth = slim_tube_log(n_points=300, k_fin_ratio=k_fin, tau_s=3000.0, noise=0.005,
                               seed=seed)
    response = client.post("/api/v1/experiments", files={"file": ("l.csv", raw, "text/csv")},
                           data={"metadata": json.dumps(metadata_for(truth, name=name))})
    assert response.status_code == 201, response.text
    return response.json(), truth


def _upload_at(client, rate_cm3_h: float) -> tuple[dict, object]:
    raw, truth = slim_tube_log(n_points=300, k_fin_ratio=0.55, tau_s=2400.0, noise=0.005,
                               seed=13, rate_cm3_h=rate_cm3_h)
    response = client.post("/api/v1/experiments", files={"file": ("m.csv", raw, "text/csv")},
                           data={"metadata": json.dumps(metadata_for(truth, name="at 75"))})
    assert response.status_code == 201, response.text
    return response.json(), truth


def _wait(client, url: str, timeout_s: float) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        body = client.get(url).json()
        if body["status"] in ("succeeded", "failed", "cancelled"):
            return body
        time.sleep(1.0)
    raise AssertionError(f"{url} not finished in {timeout_s} s: {body}")


@pytest.mark.timeout(3600)
def test_calibration_recovers_the_target_and_predicts_another_rate(client, queue) -> None:
    queue["start"]("cal1")
    queue["start"]("cal2")
    experiment, truth = _upload(client, TARGET_K, 11, "synthetic K_fin 0.45")
    accepted = client.post("/api/v1/calibrations", json={
        "experiment_id": experiment["id"], "name": "recovery",
        "vary": {"V_cr_over_U": {"values": VALUES}}, "base_groups": BASE})
    assert accepted.status_code == 202, accepted.text
    url = accepted.json()["calibration_url"]
    seen = client.get(url).json()
    assert seen["status"] == "sweeping" and seen["progress"] < 0.85
    cal = _wait(client, url, 2400)
    assert cal["status"] == "succeeded", cal["error"]
    target = cal["target"]["k_fin_ratio"]["value"]
    assert abs(target - TARGET_K) < 0.02
    chart = cal["result"]["chart"]
    refinements = cal["result"]["refinements"]
    assert [c["V_cr_over_U"] for c in chart[:3]] == VALUES
    # a confirming run more than 0.02 off joins the chart once, and the inversion is redone
    assert len(refinements) <= 1 and len(chart) == 3 + len(refinements)
    for r in refinements:
        assert abs(r["k_fin_error"]) > 0.02 and chart[3]["simulation_id"] == r["simulation_id"]
        # the calibration keeps the confirming run closest to the target
        assert abs(cal["result"]["confirmation"]["k_fin_error"]) <= abs(r["k_fin_error"])
    ks = [c["k_fin_ratio"] for c in chart[:3]]
    assert ks[0] > target > ks[-1]                     # the chart brackets the target
    calibrated = cal["result"]["calibrated"]["V_cr_over_U"]
    assert VALUES[0] < calibrated["ci95_low"] < calibrated["value"] < calibrated["ci95_high"]
    confirmation = cal["result"]["confirmation"]
    assert abs(confirmation["k_fin_ratio"]["value"] - target) < 0.05, confirmation
    S = cal["result"]["length_scale_m"]
    assert S["ci95_low"] < S["value"] < S["ci95_high"]
    prediction = cal["prediction"]
    print(f"\nrecovery: target {target:.4f}, chart {ks}, calibrated {calibrated}, confirming "
          f"run {confirmation['k_fin_ratio']['value']:.4f}, S_eff {S['value']:.3g} m, "
          f"prediction RMSE {prediction['rmse']:.4f}, refinements {refinements}")
    assert prediction["rmse"] < 0.05
    assert len(prediction["time_s"]) == len(prediction["measured"]) == len(
        prediction["predicted"])
    curve = client.get(url, params={"format": "csv", "table": "curve"})
    assert curve.status_code == 200 and curve.text.startswith("time_s,measured_k_over_k0")

    # A deeper target than the chart reaches: every run is reused, the calibration fails at
    # once with the cause, and stores no result.
    deep, _ = _upload(client, 0.10, 12, "synthetic K_fin 0.10")
    again = client.post("/api/v1/calibrations", json={
        "experiment_id": deep["id"], "vary": {"V_cr_over_U": {"values": VALUES}},
        "base_groups": BASE})
    assert again.status_code == 202 and again.json()["reused_runs"] == 3
    failed = again.json()["calibration"]
    assert failed["status"] == "failed"
    assert "cannot reach the target" in failed["error"] and "widen the range" in failed["error"]
    assert failed["result"] is None and failed["prediction"] is None

    # At 1.25 times the rate, against an experiment there: V_cr/U divided by 1.25, one run,
    # (21) with tau mapped, beside its curve. The same rate given as a number reuses the run.
    other, _ = _upload_at(client, 75.0)
    rate = other["summary"]["mean_rate_m3_s"]
    assert rate == pytest.approx(truth.rate_m3_s * 1.25, rel=1e-6)
    made = client.post(f"{url}/predictions", json={"experiment_id": other["id"]})
    assert made.status_code == 202, made.text
    ratio = rate / truth.rate_m3_s
    assert made.json()["groups"]["V_cr_over_U"] == pytest.approx(calibrated["value"] / ratio)
    purl = f"{url}/predictions/{made.json()['id']}"
    done = _wait(client, purl, 1200)
    assert done["status"] == "succeeded", done["error"]
    result = done["result"]
    print(f"at 1.25 x the rate: V_cr/U {done['groups']['V_cr_over_U']:.4f}, K_fin/K_init "
          f"{result['k_fin_ratio']['value']:.4f}, tau {result['tau_s']:.4g} s, RMSE against "
          f"the experiment there {result['rmse']:.4f}")
    # a smaller V_cr/U deposits less: between the chart's neighbours of the new value
    assert ks[1] - 0.05 < result["k_fin_ratio"]["value"] < ks[0] + 0.05
    assert result["k_fin_ratio"]["value"] > confirmation["k_fin_ratio"]["value"]
    assert result["darcy_velocity_m_s"] == pytest.approx(
        cal["result"]["darcy_velocity_m_s"] * ratio)
    assert result["rmse"] is not None and len(result["measured"]) == len(result["predicted"])
    by_rate = client.post(f"{url}/predictions", json={"rate_m3_s": rate})
    assert by_rate.status_code == 202, by_rate.text
    assert by_rate.json()["simulation_id"] == done["simulation_id"]
    again = by_rate.json()
    assert again["status"] == "succeeded"           # the run was reused: done at once
    assert again["result"]["rmse"] is None and again["result"]["measured"] is None
    assert again["result"]["T_s"] == pytest.approx(cal["prediction"]["T_s"] / ratio)
    listed = client.get(f"{url}/predictions").json()
    assert [p["id"] for p in listed] == [done["id"], again["id"]]
