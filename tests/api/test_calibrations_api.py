"""Calibrations at submission: the target fit, the sweep's runs queued or reused, and every
request that cannot be calibrated answered 422 naming the cause, with nothing stored."""

from __future__ import annotations

import json

import pytest

from tests.synthetic import metadata_for, slim_tube_log

#: A coarse, short base (the runs are only queued here: no worker consumes them).
BASE = {"S_over_dx": 20.0, "nx": 2, "t_end": 3.0}
VARY = {"V_cr_over_U": {"min": 1.5, "max": 3.0, "n": 3}}


def _upload(client, raw, meta) -> dict:
    response = client.post("/api/v1/experiments", files={"file": ("l.csv", raw, "text/csv")},
                           data={"metadata": json.dumps(meta)})
    assert response.status_code == 201, response.text
    return response.json()


@pytest.fixture
def experiment(client) -> dict:
    raw, truth = slim_tube_log(n_points=120, k_fin_ratio=0.4, noise=0.005, seed=3)
    return _upload(client, raw, metadata_for(truth))


def _counts(client) -> tuple[int, int, int]:
    cals = client.get("/api/v1/calibrations").json()["total"]
    sims = client.get("/api/v1/simulations").json()["total"]
    jobs = client.get("/api/v1/jobs").json()["total"]
    return cals, sims, jobs


def test_a_calibration_fits_its_target_and_queues_one_run_per_point(client, experiment) -> None:
    response = client.post("/api/v1/calibrations", json={
        "experiment_id": experiment["id"], "vary": VARY, "base_groups": BASE})
    assert response.status_code == 202, response.text
    body = response.json()
    cal = body["calibration"]
    assert body["reused_runs"] == 0 and response.headers["Location"] == body["calibration_url"]
    assert cal["status"] == "sweeping" and cal["result"] is None and cal["prediction"] is None
    target = cal["target"]
    assert target["variant"] in ("T fixed", "T free")
    assert abs(target["k_fin_ratio"]["value"] - 0.4) < 0.02
    k = target["k_fin_ratio"]
    assert k["ci95_low"] < k["value"] < k["ci95_high"] and k["ci95_high"] - k["ci95_low"] < 0.05
    assert {v["label"] for v in target["variants"]} == {"slim_tube (T fixed)",
                                                        "slim_tube (T free)"}
    assert [p["values"]["V_cr_over_U"] for p in cal["points"]] == [1.5, 2.25, 3.0]
    assert all(p["status"] == "queued" and not p["reused"] for p in cal["points"])
    # the held groups are the preset's, with the request's overrides
    assert cal["request"]["base_groups"]["S_over_dx"] == 20.0
    assert cal["request"]["base_groups"]["C_cr_ratio"] == 0.5
    assert "V_cr_over_U" not in cal["request"]["base_groups"]
    assert _counts(client) == (1, 3, 3)
    sims = client.get("/api/v1/simulations").json()["items"]
    assert sorted(s["groups"]["V_cr_over_U"] for s in sims) == [1.5, 2.25, 3.0]
    # progress is read from the runs
    got = client.get(cal["links"]["self"].replace("/api/v1", "/api/v1", 1)).json()
    assert got["progress"] == 0.0 and got["progress_message"] == "sweep: 0 of 3 runs done"
    listed = client.get("/api/v1/calibrations", params={"experiment_id": experiment["id"]})
    assert [c["id"] for c in listed.json()["items"]] == [cal["id"]]
    csv = client.get(f"/api/v1/calibrations/{cal['id']}", params={"format": "csv"}).text
    assert csv.splitlines()[0] == "quantity,value,ci95_low,ci95_high,unit"
    assert "target K_fin/K_init (21)" in csv and "sweeping" in csv
    points = client.get(f"/api/v1/calibrations/{cal['id']}",
                        params={"format": "csv", "table": "points"}).text.splitlines()
    assert points[0] == "V_cr_over_U,simulation_id,reused,status,k_fin_ratio,tau_star"
    assert len(points) == 4
    assert client.get(f"/api/v1/calibrations/{cal['id']}",
                      params={"format": "csv", "table": "curve"}).status_code == 409


def test_a_second_calibration_reuses_the_runs_with_identical_parameters(client, experiment):
    first = client.post("/api/v1/calibrations", json={
        "experiment_id": experiment["id"], "vary": VARY, "base_groups": BASE}).json()
    wider = {"V_cr_over_U": {"values": [1.5, 2.25, 3.0, 3.75]}}
    second = client.post("/api/v1/calibrations", json={
        "experiment_id": experiment["id"], "vary": wider, "base_groups": BASE})
    assert second.status_code == 202, second.text
    assert second.json()["reused_runs"] == 3
    ids = [p["simulation_id"] for p in second.json()["calibration"]["points"]]
    assert ids[:3] == [p["simulation_id"] for p in first["calibration"]["points"]]
    assert _counts(client) == (2, 4, 4)


def test_cancel_stops_its_own_runs_and_keeps_reused_ones(client, experiment) -> None:
    first = client.post("/api/v1/calibrations", json={
        "experiment_id": experiment["id"], "vary": VARY, "base_groups": BASE}).json()
    wider = {"V_cr_over_U": {"values": [1.5, 3.75]}}
    second = client.post("/api/v1/calibrations", json={
        "experiment_id": experiment["id"], "vary": wider, "base_groups": BASE}).json()
    url = second["calibration_url"]
    cancelled = client.post(f"{url}/cancel")
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
    statuses = {p["values"]["V_cr_over_U"]: p["status"] for p in cancelled.json()["points"]}
    assert statuses == {1.5: "queued", 3.75: "cancelled"}
    assert client.post(f"{url}/cancel").status_code == 409
    assert client.get(first["calibration_url"]).json()["status"] == "sweeping"


def test_an_experiment_without_a_fit_able_curve_is_422_and_nothing_is_stored(client) -> None:
    raw, truth = slim_tube_log(n_points=60, k_fin_ratio=0.999, noise=0.002, seed=1)
    flat = _upload(client, raw, metadata_for(truth, name="flat"))
    before = _counts(client)
    response = client.post("/api/v1/calibrations", json={
        "experiment_id": flat["id"], "vary": VARY, "base_groups": BASE})
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert detail["field"] == "experiment_id" and "no impairment" in detail["message"]
    assert _counts(client) == before


@pytest.mark.parametrize(
    ("vary", "base", "field", "fragment"),
    [
        ({"V_cr_over_U": {"min": 1.5, "max": 3.0, "n": 3}}, {"S_over_dx": 400.0},
         "vary (point 0: V_cr_over_U = 1.5)", "particles"),
        ({"V_cr_over_U": {"min": 3.0, "max": 1.5}}, BASE, "vary", "below max"),
        ({"V_cr_over_U": {"values": [1.5, -1.0]}}, BASE, "vary", "> 0"),
        ({"V_cr_over_U": VARY["V_cr_over_U"], "C_cr_ratio": {"min": 0.3, "max": 0.6, "n": 2}},
         BASE, "length_scale_m", "two varied groups"),
        ({"Re": {"min": 0.1, "max": 1, "n": 2}}, BASE, "vary", "V_cr_over_U"),
        ({"V_cr_over_U": VARY["V_cr_over_U"]}, {"D_over_S": 1.5}, "vary (point 0",
         "D_over_S"),
    ],
    ids=["too-many-particles", "min-above-max", "negative-value", "two-groups-no-length",
         "not-a-deposition-group", "bad-held-group"],
)
def test_requests_the_solver_cannot_run_are_422_naming_the_cause(client, experiment, vary, base,
                                                                  field, fragment) -> None:
    before = _counts(client)
    response = client.post("/api/v1/calibrations", json={
        "experiment_id": experiment["id"], "vary": vary, "base_groups": base})
    assert response.status_code == 422, response.text
    text = json.dumps(response.json()["detail"])
    assert fragment in text, text
    assert field in text, text
    assert _counts(client) == before


def test_an_experiment_without_a_rate_is_422(client, experiment, db_session) -> None:
    from backend.db.tables import Experiment

    row = db_session.get(Experiment, experiment["id"])
    row.summary_json = {k: v for k, v in row.summary_json.items() if k != "mean_rate_m3_s"}
    db_session.commit()
    response = client.post("/api/v1/calibrations", json={
        "experiment_id": experiment["id"], "vary": VARY, "base_groups": BASE})
    assert response.status_code == 422
    assert "rate" in response.json()["detail"]["message"]
    assert response.json()["detail"]["field"] == "experiment_id"


def test_predictions_need_a_calibration_that_succeeded(client, experiment) -> None:
    cal = client.post("/api/v1/calibrations", json={
        "experiment_id": experiment["id"], "vary": VARY, "base_groups": BASE}).json()
    url = f"{cal['calibration_url']}/predictions"
    assert client.post(url, json={"rate_m3_s": 1e-8}).status_code == 409
    assert client.post(url, json={"rate_m3_s": 1e-8, "experiment_id": 1}).status_code == 422
    assert client.get(url).json() == []
    assert client.get("/api/v1/calibrations/999999").status_code == 404


def test_a_failed_sweep_run_fails_the_calibration_naming_it_and_stops_its_runs(
        client, experiment, db_session, settings) -> None:
    """The failure path after submission: a run of the sweep fails (here its job row is
    marked so, as a worker would on a time limit); the next advance fails the calibration
    with the run named, stores no result, and cancels its other unfinished runs."""
    from backend.crud import calibrations as crud
    from backend.db.tables import Job, Simulation

    cal = client.post("/api/v1/calibrations", json={
        "experiment_id": experiment["id"], "vary": VARY, "base_groups": BASE}).json()
    point = cal["calibration"]["points"][1]
    sim = db_session.get(Simulation, point["simulation_id"])
    job = db_session.get(Job, sim.job_id)
    job.status, job.error = "failed", "SoftTimeLimitExceeded()"
    db_session.commit()
    crud.advance(db_session, settings, cal["calibration"]["id"])
    got = client.get(cal["calibration_url"]).json()
    assert got["status"] == "failed"
    assert "V_cr_over_U = 2.25" in got["error"] and "SoftTimeLimitExceeded" in got["error"]
    assert got["result"] is None and got["prediction"] is None
    assert [p["status"] for p in got["points"]] == ["cancelled", "failed", "cancelled"]
