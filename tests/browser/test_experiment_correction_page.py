"""The experiment page's correction form (PATCH) in real Chromium against the real backend and
worker: a refused value is shown, a good one derives the curve again, the fit made before is
badged stale and the history lists the change."""

from __future__ import annotations

import json
import time

import pytest

from tests.browser.conftest import WIDE
from tests.synthetic import metadata_for, slim_tube_log


def _fitted_experiment(api) -> tuple[dict, dict]:
    raw, truth = slim_tube_log(n_points=120, noise=0.002, seed=11)
    staff = api("staff")
    created = staff.post("/experiments", files={"file": ("correct-me.csv", raw, "text/csv")},
                         data={"metadata": json.dumps(metadata_for(truth, "Correct me"))})
    assert created.status_code == 201, created.text
    experiment = created.json()
    accepted = staff.post(f"/experiments/{experiment['id']}/fits", json={"model": "slim_tube"})
    assert accepted.status_code == 202, accepted.text
    job_id = accepted.json()["job"]["id"]
    deadline = time.monotonic() + 120
    while (job := staff.get(f"/jobs/{job_id}").json())["status"] not in ("succeeded", "failed", "cancelled"):
        assert time.monotonic() < deadline, job
        time.sleep(0.2)
    assert job["status"] == "succeeded", job
    return experiment, staff.get(f"/experiments/{experiment['id']}/fits").json()[0]


def test_correction_form_rederives_and_badges_the_old_fit_stale(open_page, api, live_worker) -> None:
    experiment, fit = _fitted_experiment(api)
    assert not fit["stale"]
    eid = experiment["id"]
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.goto(f"/experiments/{eid}")
    assert page.locator("#fits-table tbody tr").count() == 1
    assert page.locator("#fits-table .stale").count() == 0
    assert page.locator("#audit-table tbody tr").count() == 1
    assert page.locator("#fix-viscosity").input_value() == "1"
    assert page.locator("#fix-rate").input_value() == "60"  # not 59.99999999999999

    # A value the service refuses: the 422's message, nothing changed.
    bp.console.allow_http(422, f"/api/v1/experiments/{eid}")
    page.locator("#fix-diameter").fill("0")
    page.get_by_role("button", name="Save correction").click()
    page.wait_for_function("() => document.getElementById('fix-status').dataset.kind === 'error'")
    assert "tube_inner_diameter_m" in page.locator("#fix-status").inner_text()
    assert api("viewer").get(f"/experiments/{eid}").json()["k0_m2"] == experiment["k0_m2"]

    # Twice the viscosity: K = q mu L / (A dP) doubles, so K0 doubles and K/K0 stays.
    page.locator("#fix-diameter").fill("6.2")
    page.locator("#fix-viscosity").fill("2")
    page.locator("#fix-reason").fill("viscometer re-read")
    page.get_by_role("button", name="Save correction").click()
    page.wait_for_selector("#fits-table .stale", timeout=20_000)  # the page drawn again
    bp.wait_state("ready")
    badge = page.locator("#fits-table .stale")
    assert badge.inner_text().strip() == "stale"
    assert "made before the metadata was corrected" in badge.get_attribute("title")

    corrected = api("viewer").get(f"/experiments/{eid}").json()
    assert corrected["k0_m2"] == pytest.approx(2 * experiment["k0_m2"], rel=1e-9)
    assert corrected["final_k_over_k0"] == pytest.approx(experiment["final_k_over_k0"], rel=1e-9)
    fits = api("viewer").get(f"/experiments/{eid}/fits").json()
    assert [f["stale"] for f in fits] == [True] and fits[0]["stale_since"]
    assert badge.get_attribute("title").endswith(f"({fits[0]['stale_since']})")
    summary = page.locator("#experiment-summary").inner_text()
    assert "Viscosity (cP)\n2" in summary
    assert f"K0 (mD)\n{corrected['k0_md']:.4g}" in summary
    history = page.locator("#audit-table tbody tr").all_inner_texts()
    assert len(history) == 2 and "uploaded" in history[0]
    assert "corrected" in history[1] and "viscosity_pa_s: 0.001 → 0.002" in history[1]
    assert "(1 results marked stale)" in history[1] and "viscometer re-read" in history[1]
    assert page.locator("#fix-viscosity").input_value() == "2"
    bp.screenshot("experiment-corrected-stale-fit")
