"""Fit submission is validated before anything is queued; jobs can be read and cancelled.

Jobs here go to a queue no worker consumes, so queued jobs stay queued even while the
integration tests' worker runs.
"""

from __future__ import annotations

import json

import pytest

from tests.synthetic import metadata_for, slim_tube_log


@pytest.fixture(autouse=True)
def _idle(idle_queue) -> None:
    """Every test here queues to a queue no worker consumes."""


@pytest.fixture
def experiment(client) -> dict:
    raw, truth = slim_tube_log(n_points=40)
    response = client.post("/api/v1/experiments", files={"file": ("l.csv", raw, "text/csv")},
                           data={"metadata": json.dumps(metadata_for(truth))})
    assert response.status_code == 201, response.text
    return response.json()


@pytest.mark.parametrize(
    ("body", "fragment"),
    [
        ({"model": "nonsense"}, "unknown model"),
        ({"model": "slim_tube", "fixed": {"beta": 1}}, "unknown parameter 'beta'"),
        ({"model": "slim_tube", "bounds": {"tau": [10, 1]}}, "bounds for parameter 'tau'"),
        ({"model": "slim_tube", "x": "distance"}, "x"),
        ({"model": "slim_tube", "T": "fixed", "fixed": {"k_fin_ratio": 0.3, "tau": 5}},
         "are fixed: nothing to fit"),
        ({"model": "slim_tube", "free": ["alpha"], "fixed": {"alpha": 3}}, "both in fixed and in free"),
        ({"model": "slim_tube", "loss": "l7"}, "loss"),
        ({"model": "slim_tube", "T": "free", "initial": {"tau": -1}}, "initial value"),
        ({"model": "slim_tube", "initial": {"T": 10}}, "which is fixed"),
    ],
    ids=["unknown-model", "unknown-parameter", "inverted-bounds", "bad-x", "all-fixed",
         "fixed-and-free", "bad-loss", "initial-outside-bounds", "initial-for-fixed-T"],
)
def test_bad_fit_options_are_422_at_submission(client, experiment, body, fragment) -> None:
    before = client.get("/api/v1/jobs").json()["total"]
    response = client.post(f"/api/v1/experiments/{experiment['id']}/fits", json=body)
    assert response.status_code == 422
    assert fragment in json.dumps(response.json()["detail"])
    assert client.get("/api/v1/jobs").json()["total"] == before


def test_fit_on_missing_experiment_is_404(client, migrated) -> None:
    assert client.post("/api/v1/experiments/999999/fits",
                       json={"model": "slim_tube"}).status_code == 404


def test_queued_job_can_be_read_and_cancelled(client, experiment) -> None:
    accepted = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                           json={"model": "slim_tube", "T": "free", "free": ["alpha"]})
    assert accepted.status_code == 202
    job = accepted.json()["job"]
    assert job["status"] == "queued" and job["kind"] == "fit"
    assert job["parameters"]["free"] == ["alpha"]
    listed = client.get("/api/v1/jobs", params={"status": "queued"}).json()
    assert [j["id"] for j in listed["items"]] == [job["id"]]
    read_back = client.get(f"/api/v1/jobs/{job['id']}").json()
    assert read_back["created_at"].endswith(("Z", "+00:00")), "timestamps are UTC-aware"
    cancelled = client.post(f"/api/v1/jobs/{job['id']}/cancel").json()
    assert cancelled["status"] == "cancelled" and cancelled["finished_at"]
    assert client.post(f"/api/v1/jobs/{job['id']}/cancel").status_code == 409
    assert client.get("/api/v1/jobs/424242").status_code == 404


def test_broker_unreachable_gives_503_and_no_orphan_job(client, experiment, settings,
                                                        monkeypatch) -> None:
    from backend import queue as queue_module

    # A real Celery app whose broker port has nothing listening.
    unreachable = settings.model_copy(update={"broker_url": "redis://127.0.0.1:9/0"})
    monkeypatch.setattr(queue_module, "_client", queue_module.make_celery(unreachable))
    response = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                           json={"model": "slim_tube"})
    assert response.status_code == 503
    assert "broker" in response.json()["detail"]
    assert client.get("/api/v1/jobs").json()["total"] == 0


@pytest.mark.parametrize(
    ("body", "fragment"),
    [
        ({"models": ["slim_tube", "nonsense"]}, "models[1].model: unknown model"),
        ({"models": ["slim_tube", "slim_tube"]}, "appear twice"),
        ({"models": ["slim_tube", {"model": "slim_tube", "label": "b",
                                   "bounds": {"tau": [5, 1]}}]}, "models[1]."),
        ({"models": []}, "models"),
    ],
    ids=["unknown-model", "duplicate-label", "bad-bounds-in-second", "empty"],
)
def test_bad_comparison_options_are_422(client, experiment, body, fragment) -> None:
    response = client.post(f"/api/v1/experiments/{experiment['id']}/comparisons", json=body)
    assert response.status_code == 422
    assert fragment in json.dumps(response.json()["detail"])
    assert client.get("/api/v1/jobs").json()["total"] == 0


def test_comparison_is_queued_as_one_job(client, experiment) -> None:
    accepted = client.post(f"/api/v1/experiments/{experiment['id']}/comparisons",
                           json={"models": ["slim_tube", "long_tube", "wang_civan"]})
    assert accepted.status_code == 202, accepted.text
    assert accepted.json()["job"]["kind"] == "comparison"
    assert client.get("/api/v1/jobs").json()["total"] == 1


def test_model_needing_conditions_the_experiment_lacks_is_422(client, experiment, db_session):
    from backend.db.tables import Experiment

    row = db_session.get(Experiment, experiment["id"])
    row.summary_json = {k: v for k, v in row.summary_json.items() if k != "mean_rate_m3_s"}
    db_session.commit()
    fit = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                      json={"model": "wang_civan", "x": "time"})
    assert fit.status_code == 422
    assert "rate_m3_s" in fit.json()["detail"]["message"] and fit.json()["detail"]["field"] == "model"
    comparison = client.post(f"/api/v1/experiments/{experiment['id']}/comparisons",
                             json={"models": ["slim_tube", "wang_civan"]})
    assert comparison.status_code == 422 and comparison.json()["detail"]["field"] == "models[1]"
    # Models that need nothing beyond the curve are still accepted.
    assert client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                       json={"model": "slim_tube"}).status_code == 202


@pytest.mark.parametrize(
    ("ids", "extra", "status", "fragment"),
    [
        (lambda e: [e], {}, 422, "experiment_ids"),
        (lambda e: [e, e], {}, 422, "listed twice"),
        (lambda e: [e, e + 1], {"shared": ["beta"]}, 422, "no parameter 'beta'"),
        (lambda e: [e, e + 1], {"x": "time", "T": "fixed"}, 422, "own transit time"),
        (lambda e: [e, e + 100_000], {}, 404, "not found"),
    ],
    ids=["one-experiment", "duplicate", "unknown-shared", "T-fixed-in-time", "missing-experiment"],
)
def test_bad_joint_fit_requests(client, experiment, ids, extra, status, fragment) -> None:
    body = {"model": "slim_tube", "experiment_ids": ids(experiment["id"]),
            "shared": ["k_fin_ratio"], "x": "pvi"} | extra
    response = client.post("/api/v1/joint-fits", json=body)
    assert response.status_code == status, response.text
    assert fragment in json.dumps(response.json()["detail"])
    assert client.get("/api/v1/jobs").json()["total"] == 0


def test_parameter_csv_keeps_open_profile_bounds_distinct_from_no_interval() -> None:
    from backend.api.csv_export import parameters_csv

    text = parameters_csv([
        {"name": "beta", "value": 3.2e4, "stderr": 4e4, "ci95_low": 9e3, "ci95_high": None,
         "unit": "1/m", "fixed": False, "identifiable": False, "interval_method": "profile",
         "ci95_low_bounded": True, "ci95_high_bounded": False},
        {"name": "tau", "value": 5.0, "stderr": None, "ci95_low": None, "ci95_high": None,
         "unit": "s", "fixed": False, "identifiable": False},
    ], {"fit_id": 1})
    header, beta, tau = text.splitlines()
    assert header.endswith("identifiable,interval_method,ci95_low_bounded,ci95_high_bounded")
    assert beta == "1,beta,32000.0,40000.0,9000.0,,1/m,false,false,profile,true,false"
    assert tau == "1,tau,5.0,,,,s,false,false,,,"


def test_comparison_ranks_t_fixed_and_t_free_side_by_side_by_default(client, experiment,
                                                                       db_session) -> None:
    from backend.db.tables import Job
    from backend.specs.fits import ComparisonRequest

    accepted = client.post(f"/api/v1/experiments/{experiment['id']}/comparisons",
                           json={"models": ["slim_tube", "civan_power_law",
                                            {"model": "long_tube", "fixed": {"T": 7200.0}}]})
    assert accepted.status_code == 202, accepted.text
    job = db_session.get(Job, accepted.json()["job"]["id"])
    request = ComparisonRequest.model_validate(job.parameters)
    assert request.T == "both"
    rows = [(s["label"], s["T_mode"], s.get("fixed", {}).get("T"))
            for s in request.fit_specs(3600.0)]
    assert rows == [("slim_tube (T fixed)", "fixed", 3600.0), ("slim_tube (T free)", "free", None),
                    ("civan_power_law", None, None), ("long_tube", "fixed", 7200.0)]
    bad = client.post(f"/api/v1/experiments/{experiment['id']}/comparisons",
                      json={"models": ["slim_tube"], "T": "sometimes"})
    assert bad.status_code == 422 and "T" in json.dumps(bad.json()["detail"])
