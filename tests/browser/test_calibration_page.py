"""Start a calibration from the experiment page, watch it, and see its chart and prediction.

The cheapest configuration that still calibrates (measured 2026-12-18 on this machine, one
thread, shared): S/dx = 20, one cell, t_end 1 S/U, steady mode off; V_cr/U = 1.5 and 3.0 give
K_fin/K_init 0.72 and 0.37 from (15), about 30 s each, so a target of 0.55 lies between
them and the whole calibration (two sweep runs and the confirming run on one worker) takes
about two minutes."""

from __future__ import annotations

import pytest

from tests.browser.conftest import WIDE
from tests.browser.test_pages import _store


@pytest.mark.timeout(900)
def test_start_a_calibration_from_the_experiment_page_and_see_its_chart(open_page, api,
                                                                        live_worker) -> None:
    experiment = _store(api, "Calibrate me", n_points=200, noise=0.003, seed=7,
                        k_fin_ratio=0.55)
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.goto(f"/experiments/{experiment['id']}")
    assert "No calibration yet" in page.locator("#calibrations").inner_text()
    page.get_by_label("V_cr/U from", exact=True).fill("1.5")
    page.get_by_label("V_cr/U to", exact=True).fill("3")
    page.get_by_label("sweep points", exact=True).fill("2")
    page.get_by_label("resolution S/dx", exact=True).fill("20")
    page.get_by_label("cells along the flow", exact=True).fill("1")
    page.get_by_label("t_end (S/U)", exact=True).fill("1")
    page.get_by_label("stop each run once K/K_init levels off").set_checked(False)
    page.get_by_role("button", name="Calibrate").click()
    page.wait_for_function("() => location.hash.startsWith('#/calibrations/')", timeout=30_000)
    bp.wait_state("ready")
    cal_id = int(page.evaluate("() => location.hash.split('/').pop()"))
    page.wait_for_function(
        "() => ['succeeded', 'failed'].includes(document.getElementById('cal-status').dataset.status)",
        timeout=800_000)
    cal = api("viewer").get(f"/calibrations/{cal_id}").json()
    assert cal["status"] == "succeeded", cal["error"]
    assert cal["request"]["base_groups"]["stop_when_steady"] is False
    traces = {t["name"]: t for t in bp.plot_data("cal-chart")}
    assert traces["sweep points"]["x"] == [1.5, 3.0]
    assert traces["sweep points"]["y"] == [p["k_fin_ratio"] for p in cal["points"]]
    assert traces["target (21)"]["y"][0] == cal["target"]["k_fin_ratio"]["value"]
    value = cal["result"]["calibrated"]["V_cr_over_U"]["value"]
    assert traces["calibrated"]["x"] == [value] and 1.5 < value < 3.0
    assert traces["confirming run"]["y"] == [cal["result"]["confirmation"]["k_fin_ratio"]["value"]]
    prediction = {t["name"].split(" (")[0]: t for t in bp.plot_data("cal-prediction")}
    assert prediction["predicted"]["y"] == cal["prediction"]["predicted"]
    assert prediction["measured"]["y"] == cal["prediction"]["measured"]
    # the table is drawn after the plots' draw() resolves (two frames after plotly holds the
    # data read above): wait for it rather than read it in between
    page.wait_for_function(
        """() => [...document.querySelectorAll('#cal-summary-table tbody tr')]
                 .some((r) => r.innerText.startsWith('calibrated V_cr_over_U'))""",
        timeout=10_000)
    rows = page.locator("#cal-summary-table tbody tr").all_inner_texts()
    assert any(r.startswith("calibrated V_cr_over_U") for r in rows)
    bp.screenshot("calibration")
    page.locator("#cal-experiment").click()
    bp.wait_state("ready")
    assert f"#{cal_id}" in page.locator("#calibrations").inner_text()
