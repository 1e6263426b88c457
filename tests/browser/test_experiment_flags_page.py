"""The experiment page shows flagged gaps, spikes and segments, and overlays a published curve
(real Chromium against the real backend)."""

from __future__ import annotations

import json

from tests.browser.conftest import WIDE


def _log_with_gaps_spike_and_step() -> bytes:
    lines = ["Time (min),Inlet Pressure (psi g),Outlet Pressure (psi g),Rate (cc/min)"]
    for i in range(80):
        rate = 1.0 if i < 40 else 2.0
        p_in = 100.0 + 5.0 * rate * (1.0 + 0.01 * i)
        cell = f"{p_in:.4f}"
        if i in (15, 55):
            cell = "n/a" if i == 15 else ""
        if i == 30:
            cell = f"{100.0 + 25.0:.4f}"  # one sample at five times the pressure drop
        lines.append(f"{2 * i},{cell},100,{rate}")
    return ("\n".join(lines) + "\n").encode()


def test_gaps_spikes_segments_and_a_published_overlay(open_page, api) -> None:
    response = api("staff").post("/experiments",
                                 files={"file": ("flags.csv", _log_with_gaps_spike_and_step())},
                                 data={"metadata": json.dumps({"name": "Flags run", "viscosity_pa_s": 1e-3})})
    assert response.status_code == 201, response.text
    experiment = response.json()
    assert experiment["summary"]["n_flagged"]["missing_value"] == 2
    literature = api("viewer").get("/literature").json()["runs"]
    chosen = next(r for r in literature if r["first_author"].startswith("M.A. Ali"))

    bp = open_page("staff", WIDE)
    page = bp.page
    bp.goto(f"/experiments/{experiment['id']}")
    summary = page.locator("#experiment-summary").inner_text()
    assert "Missing values\n2" in summary and "Spikes\n1" in summary
    traces = {t["name"]: t for t in bp.plot_data("main-plot")}
    assert "spikes (1)" in traces and "missing values (2)" in traces
    series = api("viewer").get(f"/experiments/{experiment['id']}/permeability",
                               params={"columns": "time_h,pvi"}).json()["data"]
    assert traces["missing values (2)"]["x"] == [series["time_h"][15], series["time_h"][55]]
    assert traces["spikes (1)"]["x"] == [series["time_h"][30]]
    assert "2 missing values" in page.locator("#plot-status").inner_text()
    assert page.locator("#main-plot").get_attribute("data-segments") == "2"
    shapes = page.evaluate("document.getElementById('main-plot').layout.shapes.length")
    assert shapes == 2
    rows = page.locator("#segments-table tbody tr").all_inner_texts()
    assert len(rows) == 2 and "60" in rows[0] and "120" in rows[1]
    bp.screenshot("experiment-flags-segments")

    page.get_by_label("pore volumes injected").check()
    page.wait_for_function("() => document.getElementById('main-plot').dataset.plotted >= '2'")
    page.select_option("#literature-overlay", chosen["id"])
    page.wait_for_function("() => document.getElementById('main-plot').dataset.plotted >= '3'")
    overlay = next(t for t in bp.plot_data("main-plot") if t["name"].startswith("published:"))
    assert overlay["name"] == f"published: {chosen['label']}"
    assert overlay["x"] == chosen["pvi"] and overlay["y"] == chosen["k_over_k0"]
    assert chosen["source"] in page.locator("#literature-source").inner_text()
    bp.screenshot("experiment-published-overlay")
