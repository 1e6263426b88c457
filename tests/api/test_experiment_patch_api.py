"""PATCH /experiments/{id}: metadata corrected, curve derived again from the stored file, old
results marked stale (kept), the change in the audit list; bad values are a 422 and change
nothing."""

from __future__ import annotations

import json

import numpy as np
import pytest

from backend.db.tables import FitResult, ModelComparison
from tests.synthetic import metadata_for, slim_tube_log


def _upload(client, **log) -> dict:
    raw, truth = slim_tube_log(n_points=120, **log)
    response = client.post("/api/v1/experiments", files={"file": ("l.csv", raw, "text/csv")},
                           data={"metadata": json.dumps(metadata_for(truth, "Patch me"))})
    assert response.status_code == 201, response.text
    return response.json()


def _fake_results(client, db_session, experiment_id: int) -> tuple[int, int]:
    """A stored fit and comparison on the current curve (their jobs stay queued)."""
    fit_job = client.post(f"/api/v1/experiments/{experiment_id}/fits", json={"model": "slim_tube"}).json()
    cmp_job = client.post(f"/api/v1/experiments/{experiment_id}/comparisons",
                          json={"models": ["slim_tube"]}).json()
    fit = FitResult(job_id=fit_job["job"]["id"], experiment_id=experiment_id, model="slim_tube",
                    x_variable="time", success=True, rmse=0.01, aic=-10.0, bic=-9.0, report={"x": 1})
    comparison = ModelComparison(job_id=cmp_job["job"]["id"], experiment_id=experiment_id,
                                 best_model="slim_tube", report={"rows": []})
    db_session.add_all([fit, comparison])
    db_session.commit()
    return fit.id, comparison.id


def test_viscosity_correction_rederives_marks_stale_and_is_audited(client, db_session, idle_queue,
                                                                   accounts) -> None:
    body = _upload(client)
    eid = body["id"]
    assert [a["action"] for a in body["audit"]] == ["upload"]
    before = client.get(f"/api/v1/experiments/{eid}/permeability",
                        params={"columns": "k_m2,k_over_k0"}).json()["data"]
    fit_id, comparison_id = _fake_results(client, db_session, eid)

    response = client.patch(f"/api/v1/experiments/{eid}",
                            json={"metadata": {"viscosity_pa_s": 2.5e-3}, "reason": "measured again at 90 C"})
    assert response.status_code == 200, response.text
    out = response.json()
    # K = q mu L / (A dP): 2.5 times the viscosity is 2.5 times K and K0; K/K0 unchanged.
    assert out["k0_m2"] == pytest.approx(2.5 * body["k0_m2"], rel=1e-12)
    assert out["metadata"]["viscosity_pa_s"] == 2.5e-3 and out["summary"]["viscosity_pa_s"] == 2.5e-3
    after = client.get(f"/api/v1/experiments/{eid}/permeability",
                       params={"columns": "k_m2,k_over_k0"}).json()["data"]
    np.testing.assert_allclose(after["k_m2"], 2.5 * np.array(before["k_m2"]), rtol=1e-12)
    np.testing.assert_allclose(after["k_over_k0"], before["k_over_k0"], rtol=1e-12)

    entry = out["audit"][-1]
    assert entry["action"] == "update_metadata" and entry["user_email"] == accounts["staff"].email
    assert entry["reason"] == "measured again at 90 C"
    assert entry["changes"]["metadata"]["viscosity_pa_s"] == {"old": 1e-3, "new": 2.5e-3}
    assert entry["changes"]["k0_m2"]["new"] == pytest.approx(2.5 * entry["changes"]["k0_m2"]["old"])
    assert entry["changes"]["results_marked_stale"] == 2
    assert client.get(f"/api/v1/experiments/{eid}").json()["audit"] == out["audit"]

    fit = client.get(f"/api/v1/fits/{fit_id}").json()
    assert fit["stale"] is True and fit["stale_since"] is not None
    comparison = client.get(f"/api/v1/comparisons/{comparison_id}").json()
    assert comparison["stale"] is True


def test_tube_and_baseline_corrections_change_pore_volumes_and_k0(client) -> None:
    body = _upload(client)
    eid = body["id"]
    response = client.patch(f"/api/v1/experiments/{eid}", json={"metadata": {
        "tube_length_m": 9.15, "baseline_start_s": 0, "baseline_end_s": 600}})
    assert response.status_code == 200, response.text
    out = response.json()
    # Half the tube: half the pore volume (computed), twice the pore volumes injected; K
    # halves with L (K = q mu L / (A dP)).
    assert out["metadata"]["pore_volume_m3"] == pytest.approx(body["metadata"]["pore_volume_m3"] / 2)
    assert out["pvi_end"] == pytest.approx(2 * body["pvi_end"])
    assert out["summary"]["k0_source"].startswith("median of valid points in [0, 600] s")
    assert out["summary"]["baseline_n_points"] == 6  # 0, 2, ..., 10 min
    changed = out["audit"][-1]["changes"]["metadata"]
    assert {"tube_length_m", "pore_volume_m3", "baseline_start_s", "baseline_end_s"} <= set(changed)
    # null removes the user's value again
    undo = client.patch(f"/api/v1/experiments/{eid}", json={"metadata": {"tube_length_m": None}}).json()
    assert undo["metadata"]["tube_length_m"] == 18.3


def test_bad_value_is_a_422_naming_the_field_and_nothing_changes(client, db_session) -> None:
    body = _upload(client)
    eid = body["id"]
    for metadata, field in (({"viscosity_pa_s": -1}, "viscosity_pa_s"),
                            ({"viscosty_pa_s": 1e-3}, "viscosty_pa_s"),
                            ({"baseline_start_s": 1e7, "baseline_end_s": 2e7}, "baseline_start_s")):
        response = client.patch(f"/api/v1/experiments/{eid}", json={"metadata": metadata})
        assert response.status_code == 422, response.text
        assert response.json()["detail"]["field"] == field
    again = client.get(f"/api/v1/experiments/{eid}").json()
    assert again["metadata"] == body["metadata"] and again["k0_m2"] == body["k0_m2"]
    assert [a["action"] for a in again["audit"]] == ["upload"]
    assert client.patch(f"/api/v1/experiments/{eid}", json={"metadata": {}}).status_code == 422


def test_no_change_records_nothing_and_only_owner_or_admin_may_correct(client, app, accounts) -> None:
    from fastapi.testclient import TestClient

    body = _upload(client)
    eid = body["id"]
    same = client.patch(f"/api/v1/experiments/{eid}", json={"metadata": {"viscosity_pa_s": 1e-3}})
    assert same.status_code == 200 and len(same.json()["audit"]) == 1
    with TestClient(app, headers=accounts["staff2"].headers) as other:
        refused = other.patch(f"/api/v1/experiments/{eid}", json={"metadata": {"viscosity_pa_s": 2e-3}})
        assert refused.status_code == 403
    with TestClient(app, headers=accounts["admin"].headers) as admin:
        assert admin.patch(f"/api/v1/experiments/{eid}",
                           json={"metadata": {"viscosity_pa_s": 2e-3}}).status_code == 200
    with TestClient(app, headers=accounts["viewer"].headers) as viewer:
        assert viewer.patch(f"/api/v1/experiments/{eid}",
                            json={"metadata": {"viscosity_pa_s": 3e-3}}).status_code == 403


def test_correction_identical_to_another_experiment_is_409(client) -> None:
    raw, truth = slim_tube_log(n_points=60)
    meta = metadata_for(truth, "twin")
    first = client.post("/api/v1/experiments", files={"file": ("a.csv", raw)},
                        data={"metadata": json.dumps(meta)}).json()
    second = client.post("/api/v1/experiments", files={"file": ("a.csv", raw)},
                         data={"metadata": json.dumps({**meta, "viscosity_pa_s": 2e-3})}).json()
    assert first["id"] != second["id"]
    response = client.patch(f"/api/v1/experiments/{second['id']}",
                            json={"metadata": {"viscosity_pa_s": 1e-3}})
    assert response.status_code == 409 and str(first["id"]) in response.json()["detail"]["message"]
