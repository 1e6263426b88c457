"""An .xlsx log with gaps and a rate step through the real API (PostgreSQL, Redis, a worker):
segments and flags read back, and a fit restricted to the second segment runs."""

from __future__ import annotations

import time
from datetime import datetime, timedelta

import numpy as np
import pytest

from tests.spreadsheets import xlsx_bytes

pytestmark = pytest.mark.integration


def _workbook() -> bytes:
    start = datetime(2024, 3, 5, 9, 0, 0)
    rows: list[list[object]] = [["Sample", "Xlsx two rates"], ["Viscosity", "1.2 cP"], [],
                                ["Date Time", "Inlet Pressure (psi g)", "Outlet Pressure (psi g)",
                                 "Rate (cc/min)"]]
    for i in range(120):
        rate = 1.0 if i < 60 else 2.0
        impairment = 1.0 if i < 63 else 1.0 + 0.02 * (i - 62)
        p_in = 100.0 + 5.0 * rate * impairment
        rows.append([start + timedelta(minutes=2 * i), p_in, 100.0, rate])
    rows[4 + 20][1] = None  # an empty cell
    rows[4 + 90][1] = "#N/A"
    rows[4 + 40][1] = 100.0 + 5.0 * 4  # a spike: 4 x the pressure drop for one sample
    return xlsx_bytes({"Export": rows})


def test_xlsx_with_gaps_and_rate_step_through_the_real_api(client, worker) -> None:
    response = client.post("/api/v1/experiments", files={"file": ("run.xlsx", _workbook())})
    assert response.status_code == 201, response.text
    body = response.json()
    assert body["name"] == "Xlsx two rates" and body["parse"]["format"] == "xlsx"
    assert body["parse"]["sheet"] == "Export" and body["n_points"] == 120
    assert body["summary"]["viscosity_pa_s"] == pytest.approx(1.2e-3)
    assert body["parse"]["start_time"] == "2024-03-05T09:00:00"
    assert body["summary"]["n_flagged"]["missing_value"] == 2
    assert body["summary"]["n_flagged"]["spike"] == 1
    segments = body["segments"]
    assert [(s["start"], s["stop"]) for s in segments] == [(0, 60), (60, 120)]
    assert [s["rate_cm3_h"] for s in segments] == pytest.approx([60, 120])

    series = client.get(body["permeability_url"],
                        params={"columns": "time_s,flags,segment,k_over_k0_segment,source_line"}).json()
    data, bits = series["data"], series["flag_bits"]
    flags = np.array(data["flags"])
    assert np.flatnonzero(flags & bits["missing_value"]).tolist() == [20, 90]
    assert np.flatnonzero(flags & bits["spike"]).tolist() == [40]
    assert data["segment"] == [0] * 60 + [1] * 60
    assert data["time_s"][1] == 120.0 and data["source_line"][0] == 5
    # K/K0 of segment 1: 1 / (1 + 0.02 (i - 62)) at the last point (i = 119).
    assert data["k_over_k0_segment"][-1] == pytest.approx(1 / (1 + 0.02 * 57), rel=1e-9)

    accepted = client.post(f"/api/v1/experiments/{body['id']}/fits",
                           json={"model": "slim_tube", "segment": 1, "T": "free"})
    assert accepted.status_code == 202, accepted.text
    deadline = time.monotonic() + 120
    while True:
        job = client.get(accepted.json()["job_url"]).json()
        if job["status"] in ("succeeded", "failed", "cancelled"):
            break
        assert time.monotonic() < deadline, job
        time.sleep(0.3)
    assert job["status"] == "succeeded", job
    fit = client.get(job["result_url"]).json()
    report = fit["report"]
    assert report["segment"] == 1 and report["x_offset"] == pytest.approx(60 * 120.0)
    assert report["n_points"] == 59  # 60 points less the one missing value
    assert min(v for v in report["curve"]["x"] if v is not None) >= 60 * 120.0 - 1e-6
