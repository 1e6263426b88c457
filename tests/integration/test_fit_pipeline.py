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
    from backend import queue
    from backend.db.tables import Job

    raw, truth = slim_tube_log(seed=6)
    experiment = upload(client, raw, metadata_for(truth)).json()
    job = Job(kind="fit", status="cancelled", cancel_requested=True,
              parameters={"model": "slim_tube"}, experiment_id=experiment["id"])
    db_session.add(job)
    db_session.commit()
    queue.publish(queue.TASK_FIT, job.id)
    # One worker, one job at a time, in order: once the next job is done, the cancelled
    # one has been delivered and dropped.
    url = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                      json={"model": "slim_tube"}).json()["job_url"]
    assert wait_for_job(client, url)["status"] == "succeeded"
    skipped = client.get(f"/api/v1/jobs/{job.id}").json()
    assert skipped["status"] == "cancelled"
    assert skipped["started_at"] is None and skipped["deliveries"] == 0
    assert client.post(f"{url}/cancel").status_code == 409


def test_comparison_ranks_the_generating_model_first(client, worker) -> None:
    raw, truth = slim_tube_log(noise=0.01, seed=8)
    experiment = upload(client, raw, metadata_for(truth)).json()
    job_url = client.post(f"/api/v1/experiments/{experiment['id']}/comparisons", json={
        "models": ["slim_tube", "long_tube", "single_pore_blocking", "cake_filtration"],
        "T": "free"}).json()["job_url"]
    job = wait_for_job(client, job_url, timeout_s=120)
    assert job["status"] == "succeeded", job["error"]
    comparison = client.get(job["result_url"]).json()
    report = comparison["report"]
    assert comparison["best_model"] == report["best"] == "slim_tube"
    ranked = sorted((r for r in report["rows"] if r["rank"]), key=lambda r: r["rank"])
    assert ranked[0]["delta_aic"] == 0.0 and ranked[1]["delta_aic"] > 10
    assert sum(r["akaike_weight"] for r in ranked) == pytest.approx(1.0)
    table = client.get(job["result_url"], params={"format": "csv"}).text.splitlines()
    assert table[0].startswith("rank,label,model,status,aic")
    assert table[1].split(",")[:3] == ["1", "slim_tube", "slim_tube"]
    assert len(table) == 5


def test_joint_fit_shares_k_fin_across_rates(client, worker) -> None:
    ids = []
    for rate, seed in ((60.0, 9), (120.0, 10)):
        raw, truth = slim_tube_log(noise=0.01, seed=seed, rate_cm3_h=rate)
        ids.append(upload(client, raw, metadata_for(truth, f"{rate:g} cm3/h")).json()["id"])
    accepted = client.post("/api/v1/joint-fits", json={
        "model": "slim_tube", "experiment_ids": ids, "shared": ["k_fin_ratio"], "x": "pvi"})
    assert accepted.status_code == 202, accepted.text
    job = wait_for_job(client, accepted.json()["job_url"], timeout_s=120)
    assert job["status"] == "succeeded", job["error"]
    joint = client.get(job["result_url"]).json()
    assert joint["experiment_ids"] == ids and joint["success"]
    shared = {p["name"]: p for p in joint["report"]["shared"]}
    assert shared["k_fin_ratio"]["value"] == pytest.approx(truth.k_fin_ratio, rel=0.03)
    assert shared["k_fin_ratio"]["ci95_low"] < shared["k_fin_ratio"]["value"]
    # tau is a time: in pore volumes it scales with the rate, so it differs per run.
    taus = [next(p["value"] for p in d["parameters"] if p["name"] == "tau")
            for d in joint["report"]["datasets"]]
    assert taus[1] / taus[0] == pytest.approx(2.0, rel=0.15)
    table = client.get(job["result_url"], params={"format": "csv"}).text.splitlines()
    assert table[0].startswith("dataset,name,value")
    assert sum(1 for line in table if ",k_fin_ratio," in line) == 2


def test_fit_parameters_as_csv(client, worker) -> None:
    raw, truth = slim_tube_log(noise=0.01, seed=11)
    experiment = upload(client, raw, metadata_for(truth)).json()
    job = wait_for_job(client, client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                                           json={"model": "slim_tube"}).json()["job_url"])
    rows = client.get(job["result_url"], params={"format": "csv"}).text.splitlines()
    assert rows[0] == ("fit_id,experiment_id,model,name,value,stderr,ci95_low,ci95_high,unit,"
                       "fixed,identifiable,interval_method,ci95_low_bounded,ci95_high_bounded")
    by_name = {r.split(",")[3]: r.split(",") for r in rows[1:]}
    assert set(by_name) == {"k_fin_ratio", "tau", "T", "alpha", "t_onset"}
    assert float(by_name["k_fin_ratio"][4]) == pytest.approx(truth.k_fin_ratio, rel=0.05)
    assert by_name["T"][9] == "true" and by_name["T"][8] == "s"
