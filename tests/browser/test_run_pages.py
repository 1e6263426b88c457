"""Pages 4-6 in real headless Chromium against the real backend and worker: the run form
(Table 3 defaults, estimate, inline errors), the runs list and run page (live progress,
K(t)/K_init, snapshots, cancel, re-run), and the prediction page."""

from __future__ import annotations

import json
import re
import shutil
import time
from collections.abc import Iterator

import pytest
from sqlalchemy import update

from backend.db.tables import Simulation
from tests.browser.conftest import NARROW, WIDE
from tests.synthetic import metadata_for, slim_tube_log

SMALL = {"geometry": "array", "nx": 1, "ny": 1, "dx": 1e-5, "spinup_time": 2e-4, "t_end": 1e-2}
FINAL = {"succeeded", "failed", "cancelled"}


def _close(a: list, b: list, rel: float = 1e-6) -> bool:
    return len(a) == len(b) and all(
        (x is None and y is None)
        or (x is not None and y is not None and abs(x - y) <= rel * max(abs(y), 1e-300))
        for x, y in zip(a, b))


def _submit(api, who: str = "staff", **changes) -> dict:
    response = api(who).post("/simulations", json={"parameters": {**SMALL, **changes},
                                                   "new_run": True})
    assert response.status_code == 202, response.text
    return response.json()["simulation"]


def _wait_final(api, sim_id: int, timeout_s: float = 240) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        sim = api("viewer").get(f"/simulations/{sim_id}").json()
        if sim["status"] in FINAL:
            return sim
        time.sleep(0.5)
    raise TimeoutError(f"simulation {sim_id} still {sim['status']} after {timeout_s} s")


@pytest.fixture
def settle(api, settings) -> Iterator[None]:
    """After the test, stop what it left running, so the worker is idle when tables are wiped,
    and remove the runs' results (each run's folder is unique, so this only saves disk)."""
    yield
    admin = api("admin")
    for sim in admin.get("/simulations", params={"limit": 200}).json()["items"]:
        if sim["status"] not in FINAL:
            admin.post(f"/simulations/{sim['id']}/cancel")
    for sim in admin.get("/simulations", params={"limit": 200}).json()["items"]:
        _wait_final(api, sim["id"], timeout_s=120)
    shutil.rmtree(settings.results_path / "simulations", ignore_errors=True)


def _estimate(api, parameters: dict) -> dict:
    response = api("viewer").post("/simulations/estimate", json={"parameters": parameters})
    assert response.status_code == 200, response.text
    return response.json()["estimate"]


def _wait_estimate(page, particles: int) -> None:
    page.wait_for_function(
        """(n) => document.getElementById('estimate').dataset.state === 'ok'
             && document.getElementById('est-particles')?.textContent === String(n)""",
        arg=particles, timeout=20_000)


def _fill_small(page) -> None:
    page.locator("#table3-form").click()   # from Table 3's values, not the Figure 7 preset
    for name in ("nx", "ny", "dx", "spinup_time", "t_end"):
        page.locator(f"#p-{name}").fill(str(SMALL[name]))


def test_the_steady_permeability_preset_is_one_click_away(open_page, api) -> None:
    """The button loads the preset's values (rate drive, fitted walls, steady mode) into the
    form; the estimate is the API's for exactly those parameters, and the status line says
    the preset is run as it is."""
    table = {p["name"]: p for p in api("viewer").get("/simulations/parameters").json()}
    steady = {p["name"]: p for p in api("viewer").get("/simulations/presets").json()}[
        "steady_permeability"]["parameters"]
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.goto("/runs/new")
    page.locator("#steady-form").click()
    for name in ("nx", "ny", "dx", "c", "Re", "t_end", "steady_tolerance"):
        p = table[name]
        label = f"{name} ({p['unit']})" if p["unit"] else name
        value = page.get_by_label(label, exact=True).input_value()
        assert float(value) == pytest.approx(steady[name], rel=1e-12), (name, value)
    for name in ("drive", "wall_condition", "density_diffusion", "integrator"):
        assert page.get_by_label(name, exact=True).input_value() == steady[name], name
    assert page.get_by_label("stop_when_steady", exact=True).is_checked()
    assert not page.get_by_label("deposition", exact=True).is_checked()
    assert page.get_by_label("lattice_pair", exact=True).is_checked() == steady["lattice_pair"]
    assert steady["lattice_pair"] is True
    assert page.locator("#run-name").input_value() == "Steady permeability"
    _wait_estimate(page, _estimate(api, steady)["n_particles"])
    assert "steady permeability of one cell as it is" in page.locator("#run-form-status").inner_text()
    assert page.locator("#submit-run").is_enabled()


def test_form_opens_on_figure_7_and_table_3_is_one_click_away(open_page, api) -> None:
    table = {p["name"]: p for p in api("viewer").get("/simulations/parameters").json()}
    figure7 = {p["name"]: p for p in api("viewer").get("/simulations/presets").json()}[
        "paper_figure7"]["parameters"]
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.console.allow_http(422, "/api/v1/simulations/estimate")
    bp.goto("/runs/new")
    for name in ("D", "S", "nx", "dx", "mu", "c", "V_cr", "Dc", "t_end", "Re", "capture_time"):
        p = table[name]
        label = f"{name} ({p['unit']})" if p["unit"] else name
        value = page.get_by_label(label, exact=True).input_value()
        assert float(value) == pytest.approx(figure7[name], rel=1e-12), (name, value)
    assert page.get_by_label("drive", exact=True).input_value() == "rate"
    assert page.locator("#run-name").input_value() == "Paper Figure 7"
    _wait_estimate(page, _estimate(api, figure7)["n_particles"])
    assert "paper's Figure 7 as it is" in page.locator("#run-form-status").inner_text()
    bp.screenshot("run-new-figure7")

    page.locator("#table3-form").click()
    for name in ("D", "S", "nx", "ny", "dx", "mu", "rho0", "c", "g", "C_in", "C_cr_ratio", "V_cr",
                 "t_end", "spinup_time", "h_factor"):
        p = table[name]
        label = f"{name} ({p['unit']})" if p["unit"] else name
        value = page.get_by_label(label, exact=True).input_value()
        assert float(value) == p["default"], (name, value)
    assert page.get_by_label("geometry", exact=True).input_value() == table["geometry"]["default"]
    assert page.get_by_label("deposition", exact=True).is_checked() is table["deposition"]["default"]
    assert page.get_by_label("reentrainment", exact=True).is_checked() is table["reentrainment"]["default"]
    assert not page.locator("#advanced").evaluate("d => d.open")  # advanced ones collapsed
    _wait_estimate(page, _estimate(api, {})["n_particles"])
    assert page.locator("#submit-run").is_enabled()
    bp.screenshot("run-new")

    page.get_by_label("dx (m)", exact=True).fill("1e-5")
    coarse = _estimate(api, {"dx": 1e-5})
    _wait_estimate(page, coarse["n_particles"])
    assert page.locator("#est-steps").inner_text() == str(coarse["n_steps"])
    assert "dx" in page.locator("#run-form-status").inner_text()

    mu = page.get_by_label("mu (Pa s)", exact=True)
    mu.fill("-1")
    error = page.locator("#p-mu-error")
    error.wait_for()
    page.wait_for_function("() => document.getElementById('estimate').dataset.state === 'error'")
    assert "greater than 0" in error.inner_text()
    assert mu.get_attribute("aria-invalid") == "true"
    assert page.locator("#submit-run").is_disabled()
    mu.fill("0.001")
    _wait_estimate(page, coarse["n_particles"])
    assert error.inner_text() == "" and mu.get_attribute("aria-invalid") is None

    page.get_by_label("D (m)", exact=True).fill("0.0003")  # D >= S: a cross-field error
    page.wait_for_function("() => document.getElementById('p-S-error').textContent.includes('D < S')")
    assert "need D < S" in page.locator("#p-D-error").inner_text()
    assert page.locator("#submit-run").is_disabled()
    bp.screenshot("run-new-cross-field")
    page.get_by_label("nx", exact=True).fill("two")  # not a number: said at once, without the API
    page.wait_for_function("() => document.getElementById('p-nx-error').textContent.includes('not a number')")
    bp.screenshot("run-new-invalid")
    page.get_by_role("button", name="Table 3 (literal values)").click()
    _wait_estimate(page, _estimate(api, {})["n_particles"])
    assert page.locator("#p-D-error").inner_text() == "" and page.locator("#submit-run").is_enabled()
    assert "Table 3 as it is" in page.locator("#run-form-status").inner_text()
    page.get_by_role("button", name="Back to the paper's Figure 7").click()
    _wait_estimate(page, _estimate(api, figure7)["n_particles"])
    assert page.get_by_label("drive", exact=True).input_value() == "rate"


def test_limit_errors_go_to_their_field(open_page, api) -> None:
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.console.allow_http(422, "/api/v1/simulations/estimate")
    bp.goto("/runs/new")
    page.get_by_label("t_end (s)", exact=True).fill("1000")
    page.wait_for_function("() => document.getElementById('p-t_end-error').textContent.length > 0")
    assert "longer than this installation accepts" in page.locator("#p-t_end-error").inner_text()
    assert page.locator("#submit-run").is_disabled()


@pytest.mark.timeout(600)
def test_submit_a_small_run_watch_it_finish_and_move_the_slider(open_page, api, live_worker,
                                                                settle) -> None:
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.console.allow_http(409, "/cell-fit")  # the fit of a tiny run may fail: shown, not hidden
    bp.goto("/runs/new")
    _fill_small(page)
    _wait_estimate(page, _estimate(api, SMALL)["n_particles"])
    page.get_by_role("button", name="Start the run").click()
    page.wait_for_url(re.compile(r"#/runs/\d+$"))
    bp.wait_state("ready")
    sim_id = int(page.url.rsplit("/", 1)[1])
    assert page.locator("h2").first.inner_text() == f"Run #{sim_id}: Table 3"
    created = api("viewer").get(f"/simulations/{sim_id}").json()
    assert created["name"] == "Table 3"   # the form names what it was loaded with
    assert created["parameters"]["dx"] == SMALL["dx"] and created["parameters"]["nx"] == 1

    # Progress without reloading: the page's own polling carries it to the end.
    page.evaluate("window.__marker = 1")
    page.wait_for_function("() => document.getElementById('run-live').dataset.final === '1'",
                           timeout=300_000)
    assert page.evaluate("window.__marker") == 1  # the same document throughout
    live = page.locator("#run-live")
    done = api("viewer").get(f"/simulations/{sim_id}").json()
    assert done["status"] == "succeeded", done["error"]
    assert live.get_attribute("data-status") == "succeeded"
    assert page.locator("#run-badge").inner_text() == "succeeded"
    assert page.locator("#progress-text").inner_text() == "100 %"
    assert page.locator("#run-progress").evaluate("p => p.value") == 1
    assert "particle-steps/s" in page.locator("#progress-detail").inner_text()
    seen = [float(v) for v in live.get_attribute("data-seen").split(",")]
    assert seen == sorted(seen) and seen[-1] == 1.0
    assert page.locator("#cancel-run").is_hidden()

    series = api("viewer").get(f"/simulations/{sim_id}/series").json()
    run_trace = bp.plot_data("k-plot")[0]
    assert run_trace["name"] == "K/K_init (run)"
    assert _close(run_trace["x"], [t * 1e3 for t in series["data"]["t"]])
    assert _close(run_trace["y"], series["data"]["K_ratio"])
    fit = api("viewer").get(f"/simulations/{sim_id}/cell-fit")
    if fit.status_code == 200:
        curve = {t["name"]: t for t in bp.plot_data("k-plot")}["single-cell fit (15)"]
        assert _close(curve["y"], fit.json()["report"]["curve"]["y"])
    else:
        assert fit.status_code == 409
        assert fit.json()["detail"] in page.locator("#cell-fit-reason").inner_text()

    snapshots = api("viewer").get(f"/simulations/{sim_id}/snapshots").json()
    assert len(snapshots) == 11
    plot = page.locator("#snapshot-plot")

    def shown_snapshot(k: int) -> None:
        page.wait_for_function(
            """(k) => { const d = document.getElementById('snapshot-plot');
                        return d.dataset.index === String(k) && !('loading' in d.dataset); }""",
            arg=k, timeout=20_000)
        snap = api("viewer").get(f"/simulations/{sim_id}/snapshots/{k}",
                                 params={"max_particles": 20000}).json()
        assert float(plot.get_attribute("data-t")) == pytest.approx(snap["t"], rel=1e-6)
        assert int(plot.get_attribute("data-n-total")) == snap["n_total"]
        traces = {t["name"]: t for t in bp.plot_data("snapshot-plot")}
        drawn = sum(len(traces[n]["x"]) for n in ("fluid (C/C_in)", "grains / walls", "deposits"))
        assert drawn == snap["n_returned"]
        kinds = snap["fields"]["kind"]
        assert len(traces["deposits"]["x"]) == sum(1 for v in kinds if v == 2)
        assert len(traces["grains / walls"]["x"]) == sum(1 for v in kinds if v == 1)
        # the grains are drawn from the snapshot's own layout (metres in, micrometres drawn)
        circles = [c for c in bp.plot_shapes("snapshot-plot") if c["type"] == "circle"]
        grains = snap["solid"]["grains"]
        assert len(circles) == len(grains) > 0
        for c, g in zip(circles, grains):
            assert (c["x0"] + c["x1"]) / 2 == pytest.approx(g["x"] * 1e6, rel=1e-9)
            assert (c["x1"] - c["x0"]) / 2 == pytest.approx(g["radius"] * 1e6, rel=1e-9)
        assert f"{snap['t'] * 1e3:.4g} ms" in page.locator("#snapshot-label").inner_text()

    shown_snapshot(snapshots[-1]["index"])  # a finished run opens on its last snapshot
    bp.screenshot("run")
    slider = page.get_by_label("Snapshot (injection time)")
    slider.focus()
    page.keyboard.press("Home")
    for _ in range(3):
        page.keyboard.press("ArrowRight")
    shown_snapshot(snapshots[3]["index"])
    assert f"(4 of {len(snapshots)})" in page.locator("#snapshot-label").inner_text()
    page.get_by_label("velocity arrows").check()
    page.wait_for_function("""() => Array.from(document.getElementById('snapshot-plot').data)
        .some((t) => t.name.startsWith('velocity') && t.x.length > 0)""", timeout=20_000)
    bp.screenshot("run-velocity")

    # The runs list shows it, finished.
    bp.goto("/runs")
    row = page.locator(f"#runs tbody tr[data-id='{sim_id}']")
    assert "succeeded" in row.inner_text() and "100 %" in row.inner_text()
    bp.screenshot("runs-list")

    # The same parameters again: the existing run, said so, with "start a new run anyway".
    bp.goto("/runs/new")
    _fill_small(page)
    _wait_estimate(page, _estimate(api, SMALL)["n_particles"])
    page.get_by_role("button", name="Start the run").click()
    page.wait_for_url(f"**/#/runs/{sim_id}?existing=1")
    bp.wait_state("ready")
    assert "identical parameters already exists" in page.locator("#run-notice").inner_text()
    bp.screenshot("run-existing")
    page.get_by_role("button", name="Start a new run anyway").click()
    page.wait_for_function(f"() => !location.hash.startsWith('#/runs/{sim_id}')")
    bp.wait_state("ready")
    new_id = int(page.url.rsplit("/", 1)[1])
    assert new_id != sim_id
    assert api("viewer").get(f"/simulations/{new_id}").json()["parameters"] == done["parameters"]

    narrow = open_page("staff", NARROW)
    narrow.console.allow_http(409, "/cell-fit")
    for path, name in ((f"/runs/{sim_id}", "run"), ("/runs", "runs-list"), ("/runs/new", "run-new")):
        narrow.goto(path)
        if name == "run":
            narrow.page.wait_for_function(
                "() => document.getElementById('snapshot-plot').dataset.index !== undefined")
        overflow = narrow.page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
        assert overflow <= 1, f"{path} is {overflow}px wider than the window"
        unlabelled = narrow.page.evaluate("""() => [...document.querySelectorAll('input, select, textarea')]
            .filter((el) => !(el.labels && el.labels.length) && !el.getAttribute('aria-label'))
            .map((el) => el.outerHTML)""")
        assert unlabelled == []
        narrow.screenshot(name)


@pytest.mark.timeout(300)
def test_a_paired_run_says_its_k_is_the_two_lattices_mean(open_page, api, live_worker,
                                                          settle) -> None:
    """A steady permeability on two lattices (S/dx = 25, a few seconds): the run page's K
    status gives the mean K and the lattices' half-difference, as the summary has them."""
    sim = _submit(api, wall_condition="surface", density_diffusion="antuono", deposition=False,
                  inject=False, drive="rate", Re=0.01, t_end=2e-2, stop_when_steady=True,
                  steady_tolerance=0.005, lattice_pair=True)
    done = _wait_final(api, sim["id"])
    assert done["status"] == "succeeded", done["error"]
    bp = open_page("viewer", WIDE)
    bp.console.allow_http(409, "/cell-fit")  # no deposits: the cell fit may not be possible
    bp.goto(f"/runs/{sim['id']}")
    bp.wait_state("ready")
    page = bp.page
    page.wait_for_function("() => /lattices/.test(document.getElementById('k-status').textContent)")
    text = page.locator("#k-status").inner_text()
    pair = done["summary"]["lattice_pair"]
    share = 100 * pair["K_relative_half_difference"]
    assert "the mean of two lattices offset dx/8 and 3dx/8" in text, text
    shown = re.search(r"K = ([0-9.e+-]+) m², the mean", text)
    assert shown and float(shown.group(1)) == pytest.approx(done["summary"]["K_final"], rel=1e-4)
    assert re.search(r"differ by ±([0-9.e+-]+) %", text), text
    assert float(re.search(r"differ by ±([0-9.e+-]+) %", text).group(1)) == pytest.approx(
        share, rel=0.01, abs=0.005)


def test_cancel_a_longer_run(open_page, api, live_worker, settle) -> None:
    sim = _submit(api, t_end=2.0)
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.goto(f"/runs/{sim['id']}")
    page.wait_for_function("() => document.getElementById('run-live').dataset.status === 'running'",
                           timeout=120_000)
    page.wait_for_function("() => document.getElementById('run-progress').value > 0", timeout=120_000)
    assert "ETA" in page.locator("#progress-detail").inner_text()
    bp.screenshot("run-running")
    page.get_by_role("button", name="Cancel run").click()
    page.wait_for_function("() => document.getElementById('run-live').dataset.final === '1'",
                           timeout=120_000)
    assert page.locator("#run-badge").inner_text() == "cancelled"
    assert api("viewer").get(f"/simulations/{sim['id']}").json()["status"] == "cancelled"
    assert page.locator("#cancel-run").is_hidden()
    assert "No fit: the run cancelled" in page.locator("#cell-fit-reason").inner_text()
    bp.screenshot("run-cancelled")


@pytest.mark.timeout(300)
def test_rerun_with_a_change_lands_on_the_child(open_page, api, settle) -> None:
    parent = _submit(api)
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.goto(f"/runs/{parent['id']}")
    page.get_by_role("link", name="Re-run with changes").click()
    page.wait_for_function("(p) => location.hash === `#/runs/new?parent=${p}`", arg=parent["id"])
    bp.wait_state("ready")
    assert page.locator("h2").first.inner_text() == f"Re-run #{parent['id']} with changes"
    assert float(page.get_by_label("dx (m)", exact=True).input_value()) == SMALL["dx"]
    assert page.get_by_label("nx", exact=True).input_value() == "1"
    page.get_by_label("V_cr (m/s)", exact=True).fill("0.0001")
    expected = _estimate(api, {**parent["parameters"], "V_cr": 1e-4})
    _wait_estimate(page, expected["n_particles"])
    assert page.locator("#run-form-status").inner_text() == f"Changes from run #{parent['id']}: V_cr."
    bp.screenshot("run-rerun-form")
    page.get_by_role("button", name="Start the re-run").click()
    page.wait_for_function("(p) => /^#\\/runs\\/\\d+$/.test(location.hash)"
                           " && location.hash !== `#/runs/${p}`", arg=parent["id"])
    bp.wait_state("ready")
    child_id = int(page.url.rsplit("/", 1)[1])
    child = api("viewer").get(f"/simulations/{child_id}").json()
    assert child["parent_id"] == parent["id"]
    assert child["parameters"] == {**parent["parameters"], "V_cr": 1e-4}
    link = page.locator("#parent-link")
    assert link.get_attribute("href") == f"#/runs/{parent['id']}"
    link.click()
    bp.wait_state("ready")
    assert page.locator("h2").first.inner_text() == f"Run #{parent['id']}"


def test_viewer_sees_no_write_controls_and_other_staff_no_cancel(open_page, api, settle) -> None:
    sim = _submit(api, t_end=2.0)  # long enough to stay unfinished while the test looks
    assert sim["resumed_from_steps"] == []
    viewer = open_page("viewer", WIDE)
    page = viewer.page
    assert page.locator("#nav a", has_text="New run").count() == 0
    viewer.goto("/runs")
    assert page.locator("#new-run-link").count() == 0
    assert page.locator(f"#runs tbody tr[data-id='{sim['id']}']").count() == 1
    viewer.goto(f"/runs/{sim['id']}")
    assert page.locator("#cancel-run").count() == 0 and page.locator("#rerun-link").count() == 0
    assert page.locator("#run-live").get_attribute("data-status") in ("queued", "running")
    viewer.screenshot("run-viewer")
    viewer.console.allow_http(403, f"/api/v1/simulations/{sim['id']}/cancel")
    status = page.evaluate("""(id) => fetch(`/api/v1/simulations/${id}/cancel`, {method: "POST"})
        .then((r) => r.status)""", sim["id"])
    assert status == 403
    viewer.goto("/runs/new", state="error")
    assert "needs the staff role" in page.locator(".page").inner_text()

    other = open_page("staff2", WIDE)
    other.goto(f"/runs/{sim['id']}")
    assert other.page.locator("#cancel-run").is_hidden()
    assert other.page.locator("#rerun-link").is_visible()


def test_a_missing_run_says_so(open_page) -> None:
    bp = open_page("viewer", WIDE)
    bp.console.allow_http(404, "/api/v1/simulations/987654")
    bp.goto("/runs/987654", state="error")
    assert "simulation 987654 not found" in bp.page.locator(".page [role=alert]").inner_text()


def _known_cell_fit() -> dict:
    import numpy as np

    from worker.models import single_cell
    from worker.sph.postprocess import fit_single_cell

    t = np.linspace(0, 4 * 2e-3, 400)
    report = fit_single_cell(t, single_cell(t, 0.3, 2e-3), free=[])
    assert report["success"]
    return report


def test_prediction_plots_the_api_curves(open_page, api, db_session, live_worker,
                                         settle) -> None:
    raw, truth = slim_tube_log(n_points=300, noise=0.003, seed=7)
    experiment = api("staff").post(
        "/experiments", files={"file": ("p.csv", raw, "text/csv")},
        data={"metadata": json.dumps(metadata_for(truth, "Prediction flood"))}).json()
    fitted = _wait_final(api, _submit(api)["id"])
    assert fitted["status"] == "succeeded", fitted["error"]
    failed = _wait_final(api, _submit(api, V_cr=1e-4)["id"])  # finished: the worker is done with it
    # A known cell fit (the tiny run's own may fail or mean little), and a failed one.
    report = _known_cell_fit()
    db_session.execute(update(Simulation).where(Simulation.id == fitted["id"])
                       .values(cell_fit=report))
    db_session.execute(update(Simulation).where(Simulation.id == failed["id"]).values(
        cell_fit={"success": False, "message": "too few samples after the onset"}))
    db_session.commit()

    bp = open_page("viewer", WIDE)
    page = bp.page
    bp.goto("/prediction")
    assert "Choose an experiment" in page.locator("#prediction-status").inner_text()
    page.get_by_label("Experiment").select_option(str(experiment["id"]))
    page.wait_for_url(f"**experiment={experiment['id']}")
    bp.wait_state("ready")
    page.get_by_label("Run").select_option(str(fitted["id"]))
    page.wait_for_url(f"**run={fitted['id']}")
    bp.wait_state("ready")
    page.wait_for_selector("#prediction-plot .main-svg")

    def check(T: str) -> None:
        p = api("viewer").get(f"/simulations/{fitted['id']}/prediction",
                              params={"experiment": experiment["id"], "T": T}).json()
        traces = {t["name"]: t for t in bp.plot_data("prediction-plot")}
        measured = traces["K/K0 measured"]
        predicted = traces[f"slim-tube curve (21) from run #{fitted['id']}"]
        assert _close(measured["x"], [x / 3600 for x in p["measured"]["time_s"]])
        assert _close(measured["y"], p["measured"]["k_over_k0"])
        assert _close(predicted["x"], [x / 3600 for x in p["predicted"]["time_s"]])
        assert _close(predicted["y"], p["predicted"]["k_over_k0"])
        shown = float(page.locator("#prediction-rmse").inner_text())
        assert shown == pytest.approx(p["rmse"], rel=1e-2)

    check("fixed")
    bp.screenshot("prediction")
    page.get_by_label("fitted").check()
    page.wait_for_url("**T=fit")
    bp.wait_state("ready")
    page.wait_for_selector("#prediction-plot .main-svg")
    check("fit")
    assert "fitted" in page.locator("#prediction-summary").inner_text()

    # A run whose fit failed: the reason, not an empty plot.
    bp.console.allow_http(409, f"/api/v1/simulations/{failed['id']}/prediction")
    bp.goto(f"/prediction?experiment={experiment['id']}&run={failed['id']}")
    assert "too few samples after the onset" in page.locator("#prediction-status").inner_text()
    assert page.locator("#prediction-status").get_attribute("data-kind") == "error"
    assert page.locator("#prediction-plot").is_hidden()
    bp.screenshot("prediction-no-fit")

    # The run page of the run with the known fit overlays the API's fitted curve.
    bp.goto(f"/runs/{fitted['id']}")
    fit = api("viewer").get(f"/simulations/{fitted['id']}/cell-fit").json()
    curve = {t["name"]: t for t in bp.plot_data("k-plot")}["single-cell fit (15)"]
    assert _close(curve["x"], [x * 1e3 for x in fit["report"]["curve"]["x"]])
    assert _close(curve["y"], fit["report"]["curve"]["y"])
    rows = page.locator("#cell-fit-table tbody tr").all_inner_texts()
    assert rows[0].startswith("K_fin/K_init") and f"{fit['k_fin_over_k_init']['value']:.4g}" in rows[0]
    bp.screenshot("run-with-fit")

    narrow = open_page("viewer", NARROW)
    narrow.goto(f"/prediction?experiment={experiment['id']}&run={fitted['id']}")
    narrow.page.wait_for_selector("#prediction-plot .main-svg")
    overflow = narrow.page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
    assert overflow <= 1
    narrow.screenshot("prediction")


def test_sweep_page_draws_the_design_chart_from_the_api(open_page, api, live_worker,
                                                        settle) -> None:
    """A three-point sweep over V_cr (the tiny cell, a few seconds each) runs on the real
    worker; its page, reached from the runs list, plots each finished point's K_fin/K_init
    and tau U / S exactly as GET /sweeps/{id} returns them."""
    tiny = {"geometry": "array", "nx": 1, "ny": 1, "dx": 1.5625e-5, "g": 20.0, "c": 1.0,
            "Dc": 0.0, "spinup_time": 2e-3, "t_end": 2e-2, "series_every": 20,
            "reentrainment": True}   # examples/sph/tiny.toml: deposits within the run
    response = api("staff").post("/sweeps", json={
        "name": "chart", "base": tiny, "vary": {"V_cr": [1e-3, 2e-3, 4e-3]}})
    assert response.status_code == 202, response.text
    sweep_id = response.json()["id"]
    for point in response.json()["points"]:
        _wait_final(api, point["simulation_id"], timeout_s=300)
    sweep = api("viewer").get(f"/sweeps/{sweep_id}").json()
    fitted = [p for p in sweep["points"] if p["k_fin_over_k_init"] is not None]
    assert len(fitted) >= 2, sweep["points"]      # the chart has something to draw

    bp = open_page("viewer", WIDE)
    page = bp.page
    bp.console.allow_http(409, "/cell-fit")
    bp.goto("/runs")
    page.locator("#sweeps-link").click()
    bp.wait_state("ready")
    page.locator(f"#sweeps a[href='#/sweeps/{sweep_id}']").click()
    page.wait_for_url(re.compile(rf"#/sweeps/{sweep_id}$"))
    bp.wait_state("ready")
    assert page.locator("h2").first.inner_text() == f"Sweep #{sweep_id}: chart"
    page.wait_for_function(f"() => document.getElementById('chart-k').dataset.points === '{len(fitted)}'")
    k_trace = bp.plot_data("chart-k")[0]
    expected = sorted(fitted, key=lambda p: p["values"]["V_cr"])
    assert k_trace["x"] == [p["values"]["V_cr"] for p in expected]
    assert _close(k_trace["y"], [p["k_fin_over_k_init"] for p in expected])
    tau_trace = bp.plot_data("chart-tau")[0]
    with_tau = [p for p in expected if p["tau_dimensionless"] is not None]
    assert _close(tau_trace["y"], [p["tau_dimensionless"] for p in with_tau])
    assert page.locator("#sweep-table tbody tr").count() == 3
    bp.screenshot("sweep-chart")


def test_a_3d_run_from_the_form_to_its_slices_and_3d_view(open_page, api, live_worker,
                                                        settle) -> None:
    """The dimension choice opens the form on the 3-D table (one simple-cubic cell, steady
    mode on); a coarse cell runs on the real worker, and its page plots K(t) in m2, a slice
    normal to z with the sphere's cross section, and the 3-D view of the grain."""
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.goto("/runs/new")
    page.locator("#dimension-3").check()
    page.wait_for_url(re.compile(r"dimension=3"))
    bp.wait_state("ready")
    assert page.locator("#p-solid_fraction").is_visible()
    assert page.locator("#p-D").count() == 0 and page.locator("#table3-form").count() == 0
    assert page.locator("#p-stop_when_steady").is_checked()
    assert page.locator("#p-n_beads").is_hidden()          # random packs only
    page.locator("#p-geometry").select_option("random")
    assert page.locator("#p-n_beads").is_visible() and page.locator("#p-L").is_hidden()
    page.locator("#p-geometry").select_option("sc")
    page.locator("#p-spacings").fill("10")
    cell = {"geometry": "sc", "spacings": 10, "stop_when_steady": True}
    expected = api("viewer").post("/simulations/estimate", json={
        "dimension": 3, "parameters_3d": cell}).json()["estimate"]
    _wait_estimate(page, expected["n_particles"])
    assert "spacings per cube side" in page.locator("#est-groups").inner_text()
    page.get_by_role("button", name="Start the run").click()
    page.wait_for_url(re.compile(r"#/runs/\d+$"))
    bp.wait_state("ready")
    sim_id = int(page.url.rsplit("/", 1)[1])
    created = api("viewer").get(f"/simulations/{sim_id}").json()
    assert created["dimension"] == 3 and created["parameters"]["spacings"] == 10
    page.wait_for_function("() => document.getElementById('run-live').dataset.final === '1'",
                           timeout=300_000)
    done = api("viewer").get(f"/simulations/{sim_id}").json()
    assert done["status"] == "succeeded", done["error"]
    assert "3-D simple cubic cell" in page.locator("#run-facts").inner_text()
    summary = done["summary"]
    error = summary["zick_homsy_drag"] / summary["drag_reference"] - 1
    assert summary["drag_reference"] == pytest.approx(4.292)    # c = 0.125 is in the table
    assert f"{100 * error:+.1f} %" in page.locator("#run-drag-reference").inner_text()

    series = api("viewer").get(f"/simulations/{sim_id}/series").json()
    (k_trace,) = bp.plot_data("k-plot")
    assert _close(k_trace["y"], series["data"]["K"])

    snapshots = api("viewer").get(f"/simulations/{sim_id}/snapshots").json()
    last = api("viewer").get(f"/simulations/{sim_id}/snapshots/{snapshots[-1]['index']}").json()
    page.wait_for_function(
        "(k) => document.getElementById('snapshot-plot').dataset.index === String(k)",
        arg=snapshots[-1]["index"], timeout=30_000)
    plot = page.locator("#snapshot-plot")
    z0 = float(plot.get_attribute("data-z"))
    in_plane = sum(abs(z - z0) < 0.5 * last["dx"] for z in last["fields"]["z"])
    drawn = sum(len(t["x"]) for t in bp.plot_data("snapshot-plot"))
    assert drawn == in_plane > 0          # exactly the particles of one lattice plane
    shapes = plot.evaluate("d => d.layout.shapes.length")
    assert shapes >= 1                    # the sphere's cross section (and periodic images)
    traces3d = bp.plot_data("snapshot-plot-3d")
    assert [t["type"] for t in traces3d] == ["surface", "scatter3d", "scatter3d"]
    page.locator("#slice-slider").fill("0")
    page.wait_for_function(
        "(z) => document.getElementById('snapshot-plot').dataset.z !== String(z)", arg=z0)
    assert float(plot.get_attribute("data-z")) == pytest.approx(0.5 * last["dx"])
