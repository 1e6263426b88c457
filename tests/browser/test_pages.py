"""The pages in real headless Chromium against the real backend (and worker, for fits)."""

from __future__ import annotations

import json

import pytest

from tests.browser.conftest import NARROW, WIDE
from tests.synthetic import metadata_for, slim_tube_log


def _store(api, name: str, n_points: int = 200, **log) -> dict:
    raw, truth = slim_tube_log(n_points=n_points, **log)
    response = api("staff").post("/experiments", files={"file": (f"{name}.csv", raw, "text/csv")},
                                 data={"metadata": json.dumps(metadata_for(truth, name))})
    assert response.status_code == 201, response.text
    return response.json()


def _close(a: list, b: list, rel: float = 1e-9) -> bool:
    return len(a) == len(b) and all(
        (x is None and y is None)
        or (x is not None and y is not None and abs(x - y) <= rel * max(abs(y), 1e-300))
        for x, y in zip(a, b))


def test_upload_preview_save_and_the_plotted_curve_is_the_api_series(open_page, api) -> None:
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.goto("/upload")
    bp.screenshot("upload-empty")
    raw, truth = slim_tube_log(n_points=240, noise=0.002, seed=3)
    page.get_by_label("Name", exact=True).fill("Browser run 1")
    page.get_by_label("Injection rate (cm³/h)").fill("60")
    page.get_by_label("Mixture viscosity (cP)").fill("1")
    page.get_by_label("Pressure log").set_input_files(
        files=[{"name": "browser-run-1.csv", "mimeType": "text/csv", "buffer": raw}])
    page.wait_for_selector("#preview-columns")
    columns = page.locator("#preview-columns tbody tr").all_inner_texts()
    assert any("Inlet Pressure (psi)" in row and "psi" in row and "header" in row for row in columns)
    assert any("Time (min)" in row and "min" in row for row in columns)
    assert page.locator("#preview-rows tbody tr").count() == 20
    assert "240 points" in page.locator("#upload-status").inner_text()
    bp.screenshot("upload-preview")
    page.get_by_role("button", name="Save experiment").click()
    page.wait_for_url("**/#/experiments/*")
    bp.wait_state("ready")
    experiment_id = int(page.url.rsplit("/", 1)[1])
    assert page.locator("h2").first.inner_text() == "Browser run 1"

    series = api("viewer").get(f"/experiments/{experiment_id}/permeability",
                               params={"columns": "time_h,pvi,k_md,k_over_k0"}).json()["data"]
    measured = bp.plot_data("main-plot")[0]
    assert measured["type"] == "scattergl" and measured["name"] == "K/K0 measured"
    assert _close(measured["x"], series["time_h"]) and _close(measured["y"], series["k_over_k0"])
    bp.screenshot("experiment")

    page.get_by_label("pore volumes injected").check()
    page.wait_for_function("() => document.getElementById('main-plot').dataset.plotted >= '2'")
    measured = bp.plot_data("main-plot")[0]
    assert _close(measured["x"], series["pvi"]) and _close(measured["y"], series["k_over_k0"])
    page.get_by_label("K (mD)").check()
    page.wait_for_function("() => document.getElementById('main-plot').dataset.plotted >= '3'")
    measured = bp.plot_data("main-plot")[0]
    assert measured["name"] == "K measured (mD)"
    assert _close(measured["x"], series["pvi"]) and _close(measured["y"], series["k_md"])
    bp.screenshot("experiment-k-md-pvi")


def test_bad_file_and_bad_metadata_errors_shown_where_they_belong(open_page) -> None:
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.console.allow_http(422, "/api/v1/experiments/preview")
    bp.goto("/upload")
    bad = (b"Time (min),Inlet Pressure (psi),Outlet Pressure (psi)\n"
           b"0,1010,1000\n2,1011,1000\n4,abc,1000\n6,1013,1000\n")
    page.get_by_label("Name", exact=True).fill("Bad file")
    page.get_by_label("Injection rate (cm³/h)").fill("60")
    page.get_by_label("Mixture viscosity (cP)").fill("1")
    page.get_by_label("Pressure log").set_input_files(
        files=[{"name": "bad.csv", "mimeType": "text/csv", "buffer": bad}])
    problem = page.locator("#file-problem .line-problem")
    problem.wait_for()
    text = problem.inner_text()
    assert "Line 4" in text and "Inlet Pressure (psi)" in text and "abc" in text
    assert page.locator("#file-problem pre .bad").inner_text().strip() == "4  4,abc,1000"
    assert page.locator("#save-button").is_disabled()
    bp.screenshot("upload-bad-file")

    good, _ = slim_tube_log(n_points=30)
    page.get_by_label("Pressure log").set_input_files(
        files=[{"name": "good.csv", "mimeType": "text/csv", "buffer": good}])
    page.locator("#preview-columns").wait_for()
    page.get_by_text("Tube (defaults: the paper's tube)").wait_for()
    page.get_by_label("Porosity").fill("1.5")
    page.get_by_role("button", name="Preview").click()
    porosity_error = page.locator("#up-porosity-error")
    porosity_error.wait_for()
    assert "porosity" in porosity_error.inner_text() and "< 1" in porosity_error.inner_text()
    assert page.get_by_label("Porosity").get_attribute("aria-invalid") == "true"
    assert page.locator("#save-button").is_disabled()
    bp.screenshot("upload-bad-metadata")
    page.get_by_label("Porosity").fill("0.27")
    page.get_by_label("Mixture viscosity (cP)").fill("")
    page.get_by_role("button", name="Preview").click()
    viscosity_error = page.locator("#up-viscosity_cp-error")
    viscosity_error.wait_for()
    assert "a mixture viscosity is needed" in viscosity_error.inner_text()
    assert porosity_error.inner_text() == ""
    page.get_by_label("Mixture viscosity (cP)").fill("1")
    page.get_by_role("button", name="Preview").click()
    page.locator("#save-button:not([disabled])").wait_for()
    assert viscosity_error.inner_text() == "" and page.locator("#file-problem").inner_text() == ""


def test_list_sorts_filters_and_opens(open_page, api) -> None:
    for name in ("Charlie flood", "Alpha flood", "Bravo flood"):
        _store(api, name, n_points=40)
    bp = open_page("staff", WIDE)
    page = bp.page
    names = lambda: page.locator("#experiments tbody tr td:first-child").all_inner_texts()  # noqa: E731
    assert names() == ["Bravo flood", "Alpha flood", "Charlie flood"]  # newest first
    page.get_by_role("button", name="Sort by Name, ascending").click()
    bp.wait_state("ready")
    page.wait_for_function("() => document.querySelector('th[aria-sort=ascending]') !== null")
    assert names() == ["Alpha flood", "Bravo flood", "Charlie flood"]
    page.get_by_role("button", name="Sort by Name, descending").click()
    page.wait_for_function("() => document.querySelector('th[aria-sort=descending]') !== null")
    assert names() == ["Charlie flood", "Bravo flood", "Alpha flood"]
    bp.screenshot("experiments-list")
    page.get_by_label("Name contains").fill("bravo")
    page.get_by_label("Name contains").press("Enter")
    page.wait_for_function("() => document.querySelectorAll('#experiments tbody tr').length === 1")
    bp.wait_state("ready")
    assert names() == ["Bravo flood"]
    page.get_by_role("link", name="Bravo flood").click()
    bp.wait_state("ready")
    assert page.locator("h2").first.inner_text() == "Bravo flood"
    assert page.locator("#main-plot .main-svg").count() > 0


@pytest.mark.timeout(300)
def test_run_a_fit_and_a_comparison_and_see_them(open_page, api, live_worker) -> None:
    experiment = _store(api, "Fit me", n_points=200, noise=0.003, seed=5)
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.goto(f"/experiments/{experiment['id']}")
    assert "No fits yet" in page.locator("#fits").inner_text()
    page.get_by_label("Model", exact=True).select_option("slim_tube")
    page.get_by_role("button", name="Run fit").click()
    page.wait_for_function("() => document.getElementById('fit-status').dataset.kind === 'ok'",
                           timeout=120_000)
    fits = api("viewer").get(f"/experiments/{experiment['id']}/fits").json()
    assert len(fits) == 1 and fits[0]["success"]
    fit = fits[0]
    traces = {t["name"]: t for t in bp.plot_data("main-plot")}
    curve = traces[f"#{fit['id']} slim_tube"]
    assert _close(curve["x"], [x / 3600 for x in fit["report"]["curve"]["x"]])
    assert _close(curve["y"], fit["report"]["curve"]["y"])
    residuals = {t["name"]: t for t in bp.plot_data("residual-plot")}[f"#{fit['id']} slim_tube"]
    assert _close(residuals["y"], fit["report"]["residuals"])
    params = page.locator(".params-table tbody tr").all_inner_texts()
    k_fin = next(p for p in fit["report"]["parameters"] if p["name"] == "k_fin_ratio")
    assert any(row.startswith("k_fin_ratio") and f"{k_fin['value']:.5g}"[:5] in row for row in params)
    assert abs(k_fin["value"] - 0.3) < 0.03
    href = page.locator("#fits-table a", has_text="CSV").get_attribute("href")
    assert href == f"/api/v1/fits/{fit['id']}?format=csv"

    boxes = page.locator("#cmp-form input[name=models]")
    for i in range(boxes.count()):
        box = boxes.nth(i)
        box.set_checked(box.get_attribute("value") in ("slim_tube", "long_tube"))
    page.get_by_role("button", name="Compare models").click()
    page.wait_for_function("() => document.getElementById('cmp-status').dataset.kind === 'ok'",
                           timeout=120_000)
    ranking = page.locator("#comparison-table tbody tr").all_inner_texts()
    comparison = api("viewer").get(f"/experiments/{experiment['id']}/comparisons").json()[-1]
    # T fixed and T free side by side (the default): two rows per model, each labelled.
    assert len(ranking) == 4 and comparison["best_model"] in ranking[0]
    labels = {r["label"] for r in comparison["report"]["rows"]}
    assert labels == {"slim_tube (T fixed)", "slim_tube (T free)", "long_tube (T fixed)",
                      "long_tube (T free)"}
    bp.screenshot("experiment-fit-comparison")


def test_viewer_sees_no_write_controls_and_the_api_refuses_writes(open_page, api) -> None:
    experiment = _store(api, "Read only", n_points=40)
    bp = open_page("viewer", WIDE)
    page = bp.page
    assert page.locator("#nav a", has_text="Upload").count() == 0
    assert page.locator("a.button", has_text="Upload").count() == 0
    bp.goto(f"/experiments/{experiment['id']}")
    assert page.locator("#fit-form").count() == 0 and page.locator("#cmp-form").count() == 0
    bp.console.allow_http(403, f"/api/v1/experiments/{experiment['id']}/fits")
    status = page.evaluate("""(id) => fetch(`/api/v1/experiments/${id}/fits`, {method: "POST",
        headers: {"content-type": "application/json"}, body: JSON.stringify({model: "slim_tube"})})
        .then((r) => r.status)""", experiment["id"])
    assert status == 403
    bp.goto("/upload", state="error")
    assert "needs the staff role" in page.locator(".page").inner_text()
    bp.screenshot("viewer-upload-refused")


def test_api_errors_are_shown_not_swallowed(open_page) -> None:
    bp = open_page("staff", WIDE)
    bp.console.allow_http(404, "/api/v1/experiments/987654")
    bp.goto("/experiments/987654", state="error")
    assert "experiment 987654 not found" in bp.page.locator(".page [role=alert]").inner_text()


def test_narrow_window_fits_and_keyboard_reaches_the_controls(open_page, api) -> None:
    experiment = _store(api, "Narrow", n_points=80)
    bp = open_page("staff", NARROW)
    page = bp.page
    for path, name in (("/experiments", "experiments-list"), ("/upload", "upload-empty"),
                       (f"/experiments/{experiment['id']}", "experiment")):
        bp.goto(path)
        overflow = page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
        assert overflow <= 1, f"{path} is {overflow}px wider than the window"
        bp.screenshot(name)
    # Every control is labelled and reachable with Tab.
    unlabelled = page.evaluate("""() => [...document.querySelectorAll('input, select, textarea')]
        .filter((el) => !(el.labels && el.labels.length) && !el.getAttribute('aria-label'))
        .map((el) => el.outerHTML)""")
    assert unlabelled == []
    reached = set()
    for _ in range(60):
        page.keyboard.press("Tab")
        reached.add(page.evaluate("document.activeElement.id || document.activeElement.textContent"))
    assert {"fit-model", "fit-button", "series-csv"} <= reached
