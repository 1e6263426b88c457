"""End to end on the real parts: upload through the API into PostgreSQL, fit on a real
Celery worker process over Redis, poll the job, read the result back."""

from __future__ import annotations

import json
import time

import pytest

from tests.synthetic import metadata_for, slim_tube_log

pytestmark = pytest.mark.integration


def upload(client, raw: bytes, metadata: dict, filename: str = "log.csv"):
    return client.post("/api/v1/experiments", files={"file": (filename, raw, "text/csv")},
                       data={"metadata": json.dumps(metadata)})


def wait_for_job(client, job_url: str, timeout_s: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = client.get(job_url).json()
        if job["status"] in ("succeeded", "failed", "cancelled"):
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_url} did not finish in {timeout_s} s: {job}")


def test_upload_fit_and_read_back(client, worker) -> None:
    raw, truth = slim_tube_log(noise=0.01, seed=3)
    created = upload(client, raw, metadata_for(truth))
    assert created.status_code == 201, created.text
    experiment = created.json()
    assert experiment["k0_m2"] == pytest.approx(truth.k0_m2, rel=0.02)

    accepted = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                           json={"model": "slim_tube", "x": "time", "T": "free"})
    assert accepted.status_code == 202, accepted.text
    job_url = accepted.json()["job_url"]
    assert accepted.headers["location"] == job_url

    job = wait_for_job(client, job_url)
    assert job["status"] == "succeeded", job["error"]
    assert job["progress"] == 1.0
    assert job["provenance"]["numpy"] and job["provenance"]["package_version"]
    assert job["deliveries"] == 1

    fit = client.get(job["result_url"]).json()
    params = {p["name"]: p for p in fit["report"]["parameters"]}
    # 1 % noise on 300 points: the truth lies inside the 95 % intervals (checked by the
    # coverage tests in tests/unit/models); here a loose 5 % check on the estimate.
    assert params["k_fin_ratio"]["value"] == pytest.approx(truth.k_fin_ratio, rel=0.05)
    assert params["T"]["value"] == pytest.approx(truth.T_s, rel=0.05)
    assert params["tau"]["value"] == pytest.approx(truth.tau_s, rel=0.15)
    assert fit["report"]["curve"]["x"] and len(fit["report"]["residuals"]) == 300
    listed = client.get(f"/api/v1/experiments/{experiment['id']}/fits").json()
    assert [f["id"] for f in listed] == [fit["id"]]


def test_fit_with_T_fixed_from_experiment(client, worker) -> None:
    raw, truth = slim_tube_log(noise=0.01, seed=4)
    experiment = upload(client, raw, metadata_for(truth)).json()
    assert experiment["summary"]["front_transit_time_s"] == pytest.approx(truth.T_s, rel=0.01)
    job_url = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                          json={"model": "slim_tube", "T": "fixed"}).json()["job_url"]
    job = wait_for_job(client, job_url)
    assert job["status"] == "succeeded", job["error"]
    params = {p["name"]: p for p in client.get(job["result_url"]).json()["report"]["parameters"]}
    assert params["T"]["fixed"] and params["T"]["value"] == pytest.approx(truth.T_s, rel=0.01)
    assert params["k_fin_ratio"]["value"] == pytest.approx(truth.k_fin_ratio, rel=0.05)


def test_long_tube_fit_on_pore_volumes(client, worker) -> None:
    raw, truth = slim_tube_log(noise=0.005, seed=5, tau_s=300.0)
    experiment = upload(client, raw, metadata_for(truth)).json()
    job_url = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                          json={"model": "long_tube", "x": "pvi", "T": "fixed"}).json()["job_url"]
    job = wait_for_job(client, job_url)
    assert job["status"] == "succeeded", job["error"]
    fit = client.get(job["result_url"]).json()
    assert fit["x_variable"] == "pvi"
    params = {p["name"]: p for p in fit["report"]["parameters"]}
    assert params["T"]["value"] == 1.0 and params["T"]["unit"] == "PV"
    # (22) is (21) without the tau smoothing: with tau << T it recovers K_fin/K_init closely.
    assert params["k_fin_ratio"]["value"] == pytest.approx(truth.k_fin_ratio, rel=0.1)


def test_worker_skips_a_job_cancelled_before_delivery(client, worker, db_session) -> None:
    from backend.db.models import Job
    from worker.celery_app import celery_app

    raw, truth = slim_tube_log(seed=6)
    experiment = upload(client, raw, metadata_for(truth)).json()
    job = Job(kind="fit", status="cancelled", cancel_requested=True,
              parameters={"model": "slim_tube"}, experiment_id=experiment["id"])
    db_session.add(job)
    db_session.commit()
    celery_app.send_task("worker.tasks.run_fit", args=[job.id])
    # One worker, one job at a time, in order: once the next job is done, the cancelled
    # one has been delivered and dropped.
    url = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                      json={"model": "slim_tube"}).json()["job_url"]
    assert wait_for_job(client, url)["status"] == "succeeded"
    skipped = client.get(f"/api/v1/jobs/{job.id}").json()
    assert skipped["status"] == "cancelled"
    assert skipped["started_at"] is None and skipped["deliveries"] == 0
    assert client.post(f"{url}/cancel").status_code == 409
