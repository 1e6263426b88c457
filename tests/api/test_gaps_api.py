"""Uploads with gaps and spikes through the API: kept, flagged, counted and returned."""

from __future__ import annotations

import json

import numpy as np

from tests.synthetic import metadata_for, slim_tube_log


def _with_gaps_and_a_spike() -> tuple[bytes, dict]:
    raw, truth = slim_tube_log(n_points=200, noise=0.002, seed=4)
    lines = raw.decode().splitlines()  # lines[2] is the first data row
    for row, marker in ((50, ""), (80, "n/a"), (120, "#N/A")):
        t, p_in, p_out = lines[2 + row].split(",")
        lines[2 + row] = f"{t},{marker},{p_out}"
    t, p_in, p_out = lines[2 + 150].split(",")
    dp = float(p_in) - float(p_out)
    lines[2 + 150] = f"{t},{float(p_out) + 3 * dp:.5f},{p_out}"
    return ("\n".join(lines) + "\n").encode(), metadata_for(truth, "gappy")


def test_gaps_and_a_spike_are_kept_flagged_and_counted(client) -> None:
    raw, metadata = _with_gaps_and_a_spike()
    response = client.post("/api/v1/experiments", files={"file": ("gappy.csv", raw, "text/csv")},
                           data={"metadata": json.dumps(metadata)})
    assert response.status_code == 201, response.text
    body = response.json()
    assert body["n_points"] == 200
    assert body["summary"]["n_flagged"]["missing_value"] == 3
    assert body["summary"]["n_flagged"]["spike"] == 1
    assert body["parse"]["missing_cells"] == {"Inlet Pressure (psi)": 3}
    series = client.get(body["permeability_url"], params={"columns": "flags,k_over_k0,source_line"}).json()
    bits = series["flag_bits"]
    flags = np.array(series["data"]["flags"])
    assert np.flatnonzero(flags & bits["missing_value"]).tolist() == [50, 80, 120]
    assert np.flatnonzero(flags & bits["spike"]).tolist() == [150]
    assert [series["data"]["k_over_k0"][i] for i in (50, 80, 120)] == [None, None, None]
    assert series["data"]["source_line"][50] == 53  # 1-based line of the file


def test_a_non_numeric_token_is_still_a_422_and_nothing_stored(client) -> None:
    raw, truth = slim_tube_log(n_points=20)
    lines = raw.decode().splitlines()
    t, _, p_out = lines[7].split(",")
    lines[7] = f"{t},7O1,{p_out}"
    response = client.post("/api/v1/experiments", files={"file": ("typo.csv", ("\n".join(lines)).encode())},
                           data={"metadata": json.dumps(metadata_for(truth))})
    assert response.status_code == 422
    detail = response.json()["detail"]
    assert detail["line"] == 8 and detail["column"] == "Inlet Pressure (psi)" and "'7O1'" in detail["message"]
    assert client.get("/api/v1/experiments").json()["total"] == 0


def test_fit_request_may_include_spikes(client, idle_queue) -> None:
    raw, metadata = _with_gaps_and_a_spike()
    experiment = client.post("/api/v1/experiments", files={"file": ("g.csv", raw)},
                             data={"metadata": json.dumps(metadata)}).json()
    accepted = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                           json={"model": "slim_tube", "include_spikes": True})
    assert accepted.status_code == 202, accepted.text
    job = client.get(accepted.json()["job_url"]).json()
    assert job["parameters"]["include_spikes"] is True
    refused = client.post(f"/api/v1/experiments/{experiment['id']}/fits",
                          json={"model": "slim_tube", "include_spikes": "sometimes"})
    assert refused.status_code == 422
