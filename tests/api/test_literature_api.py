"""GET /api/v1/literature serves the shipped published curves with their sources."""

import numpy as np

from worker.models.literature import load_runs


def test_lists_every_run_with_points_source_and_conditions(client) -> None:
    response = client.get("/api/v1/literature")
    assert response.status_code == 200, response.text
    body = response.json()
    assert "Digitized" in body["provenance"]
    runs = {r["id"]: r for r in body["runs"]}
    truth = {r.run_id: r for r in load_runs()}
    assert set(runs) == set(truth)
    for run_id, run in runs.items():
        assert run["n_points"] == len(run["pvi"]) == len(run["k_over_k0"]) == truth[run_id].pvi.size
        np.testing.assert_allclose(run["k_over_k0"], truth[run_id].k_ratio)
        assert run["source"].startswith("doi.org/")
        assert run["conditions"]["rate_cm3_h"] == truth[run_id].rate_cm3_h
    ali = [r for r in runs.values() if r["first_author"].startswith("M.A. Ali")]
    assert len(ali) == 3 and {r["conditions"]["rock_type"] for r in ali} == {"Carbonate"}


def test_one_run_by_id_and_unknown_is_404(client, viewer_client) -> None:
    first = client.get("/api/v1/literature").json()["runs"][0]
    one = viewer_client.get(f"/api/v1/literature/{first['id']}")
    assert one.status_code == 200 and one.json() == first
    missing = client.get("/api/v1/literature/no-such-run")
    assert missing.status_code == 404 and "GET /api/v1/literature" in missing.json()["detail"]


def test_needs_sign_in(anon_client) -> None:
    assert anon_client.get("/api/v1/literature").status_code == 401
