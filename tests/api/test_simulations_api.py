"""Pore-scale run submission: validation, cost estimate, identity, cancel, re-run, sweeps.

Runs here go to a queue no worker consumes; running them is tested in tests/worker and
tests/integration.
"""

from __future__ import annotations

import json
import math

import pytest

from worker.sph.config import SPHConfig
from worker.sph.geometry import build_geometry

SMALL = {"geometry": "array", "nx": 1, "ny": 1, "dx": 1.25e-5, "t_end": 2e-3}


@pytest.fixture(autouse=True)
def _idle(idle_queue) -> None:
    """Every test here queues to a queue no worker consumes."""


def test_parameter_table_carries_the_solvers_defaults(client) -> None:
    table = {row["name"]: row for row in client.get("/api/v1/simulations/parameters").json()}
    defaults = SPHConfig()
    for name in ("D", "S", "dx", "mu", "rho0", "c", "V_cr", "C_cr_ratio", "t_end", "g"):
        assert table[name]["default"] == getattr(defaults, name), name
    assert table["D"]["unit"] == "m" and table["mu"]["unit"] == "Pa s"
    assert table["geometry"]["choices"] == ["array", "channel"]
    assert "threads" not in table and "checkpoint_every" not in table  # the service sets these


def test_estimate_counts_particles_and_steps(client) -> None:
    response = client.post("/api/v1/simulations/estimate", json={"parameters": SMALL})
    assert response.status_code == 200, response.text
    body = response.json()
    cfg = SPHConfig(**SMALL)
    geometry = build_geometry(cfg)
    estimate = body["estimate"]
    assert estimate["n_particles"] == geometry.n_total
    assert estimate["n_steps"] == math.ceil(cfg.t_end / cfg.time_step() - 1e-9)
    assert estimate["particle_steps"] == estimate["n_particles"] * estimate["n_steps"]
    assert estimate["expected_minutes"] == pytest.approx(
        estimate["particle_steps"] / estimate["throughput_particle_steps_per_s"] / 60)
    assert set(estimate["dimensionless_groups"]) >= {"Re", "Pe", "Ma"}
    # Default snapshots: 11 evenly over [0, t_end].
    assert body["parameters"]["snapshot_times"] == pytest.approx(
        [SMALL["t_end"] * k / 10 for k in range(11)])


@pytest.mark.parametrize(("parameters", "loc", "fragment"), [
    ({"mu": -1.0}, ["body", "parameters", "mu"], "greater than 0"),
    ({"Cr": 2.0}, ["body", "parameters", "Cr"], "less than or equal to 1"),
    ({"geometry": "hexagonal"}, ["body", "parameters", "geometry"], "array"),
    ({"nx": 0}, ["body", "parameters", "nx"], "greater than or equal to 1"),
    ({"D": 3e-4}, ["body", "parameters"], "need D < S"),
    ({"shape": "round"}, ["body", "parameters", "shape"], "Extra inputs"),
    ({"snapshot_times": [0.0, 1.0]}, ["body", "parameters"], "snapshot_times"),
    ({"capture_factor": 1.5}, ["body", "parameters", "capture_factor"], "less than or equal"),
    ({"dt": 2.5e16}, ["body", "parameters"], "exceeds the stability limit"),  # the fuzzer
    ({"t_end": "soon"}, ["body", "parameters", "t_end"], "valid number"),
])
def test_bad_parameters_are_422_naming_them(client, parameters, loc, fragment) -> None:
    for path in ("/api/v1/simulations", "/api/v1/simulations/estimate"):
        response = client.post(path, json={"parameters": {**SMALL, **parameters}})
        assert response.status_code == 422, response.text
        errors = response.json()["detail"]
        assert any(e["loc"] == loc and fragment in e["msg"] for e in errors), errors
    assert client.get("/api/v1/simulations").json()["total"] == 0  # nothing stored


@pytest.mark.parametrize(("parameters", "field", "fragment"), [
    ({"t_end": 1e6}, "parameters.t_end", "longer than this installation accepts"),
    ({"dx": 2e-7, "nx": 8, "ny": 8}, "parameters.dx", "particles"),
    ({"dt": 5e-324}, "parameters.dt", "too small"),  # t_end / dt overflows: found by the fuzzer
    ({"dt": 1e-250}, "parameters.dt", "steps"),
    ({"Cr": 5e-324}, "parameters.Cr", "too small"),  # dt underflows to 0: the fuzzer too
])
def test_runs_past_the_limits_are_422_naming_the_field(client, parameters, field,
                                                       fragment) -> None:
    response = client.post("/api/v1/simulations", json={"parameters": {**SMALL, **parameters}})
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert detail["field"] == field and fragment in detail["message"], detail


def test_identical_parameters_return_the_existing_run(client, accounts) -> None:
    first = client.post("/api/v1/simulations", json={"parameters": SMALL})
    assert first.status_code == 202, first.text
    body = first.json()
    sim = body["simulation"]
    assert body["existing"] is False and first.headers["location"] == body["simulation_url"]
    assert sim["status"] == "queued" and sim["owner_id"] == accounts["staff"].id
    assert sim["n_particles"] == body["simulation"]["estimate"]["n_particles"]
    again = client.post("/api/v1/simulations", json={"parameters": dict(SMALL)})
    assert again.status_code == 200 and again.json()["existing"] is True
    assert again.json()["simulation"]["id"] == sim["id"]
    # Spelling a default out is the same run; asking for a new one is not.
    spelled = client.post("/api/v1/simulations", json={"parameters": {**SMALL, "mu": 1e-3}})
    assert spelled.json()["simulation"]["id"] == sim["id"]
    new = client.post("/api/v1/simulations", json={"parameters": SMALL, "new_run": True})
    assert new.status_code == 202 and new.json()["simulation"]["id"] != sim["id"]
    listed = client.get("/api/v1/simulations", params={"status": "queued"}).json()
    assert listed["total"] == 2


def test_cancel_a_queued_run_and_rerun_with_changes(client, app, accounts) -> None:
    from fastapi.testclient import TestClient

    sim = client.post("/api/v1/simulations", json={"parameters": SMALL}).json()["simulation"]
    with TestClient(app, headers=accounts["staff2"].headers) as other:
        assert other.post(f"/api/v1/simulations/{sim['id']}/cancel").status_code == 403
    cancelled = client.post(f"/api/v1/simulations/{sim['id']}/cancel")
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
    assert client.post(f"/api/v1/simulations/{sim['id']}/cancel").status_code == 409
    # A cancelled run is not "the existing run" for identical parameters.
    assert client.post("/api/v1/simulations", json={"parameters": SMALL}).status_code == 202

    rerun = client.post(f"/api/v1/simulations/{sim['id']}/rerun",
                        json={"changes": {"V_cr": 1e-4, "t_end": 4e-3}})
    assert rerun.status_code == 202, rerun.text
    child = rerun.json()["simulation"]
    assert child["parent_id"] == sim["id"]
    assert child["parameters"]["V_cr"] == 1e-4 and child["parameters"]["D"] == SMALL.get(
        "D", SPHConfig().D)
    assert child["parameters"]["snapshot_times"][-1] == pytest.approx(4e-3)
    bad = client.post(f"/api/v1/simulations/{sim['id']}/rerun", json={"changes": {"mu": 0}})
    assert bad.status_code == 422
    assert bad.json()["detail"][0]["loc"] == ["body", "changes", "mu"]


def test_results_are_409_until_the_run_has_them(client) -> None:
    sim = client.post("/api/v1/simulations", json={"parameters": SMALL}).json()["simulation"]
    base = f"/api/v1/simulations/{sim['id']}"
    assert client.get(f"{base}/cell-fit").status_code == 409
    assert client.get(f"{base}/snapshots").json() == []
    assert client.get(f"{base}/snapshots/0").status_code == 404
    series = client.get(f"{base}/series").json()
    assert series["n_samples"] == 0 and series["status"] == "queued"
    assert client.get("/api/v1/simulations/987654").status_code == 404


def test_sweep_queues_one_run_per_point(client) -> None:
    response = client.post("/api/v1/sweeps", json={
        "name": "critical speed x concentration", "base": SMALL,
        "vary": {"V_cr": [1e-4, 2e-4, 4e-4], "C_cr_ratio": [0.3, 0.6]}})
    assert response.status_code == 202, response.text
    sweep = response.json()
    assert sweep["n_points"] == 6 and sweep["status_counts"] == {"queued": 6}
    values = sorted((p["values"]["V_cr"], p["values"]["C_cr_ratio"]) for p in sweep["points"])
    assert values == sorted((v, c) for v in (1e-4, 2e-4, 4e-4) for c in (0.3, 0.6))
    runs = client.get("/api/v1/simulations", params={"sweep_id": sweep["id"]}).json()
    assert runs["total"] == 6
    for run in runs["items"]:
        assert run["parameters"]["V_cr"] == run["sweep_point"]["V_cr"]
    assert client.get(f"/api/v1/sweeps/{sweep['id']}").json()["points"] == sweep["points"]


@pytest.mark.parametrize(("vary", "field", "fragment"), [
    ({"geometry": [1.0]}, "vary.geometry", "cannot be varied"),
    ({"nx": [1, 1.5]}, "vary.nx", "whole numbers"),
    ({"V_cr": []}, "vary.V_cr", "no values"),
    ({"V_cr": list(range(1, 10)), "C_cr_ratio": [0.1] * 10}, "vary", "at most"),
])
def test_bad_sweeps_are_422_and_store_nothing(client, vary, field, fragment) -> None:
    response = client.post("/api/v1/sweeps", json={"base": SMALL, "vary": vary})
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert detail["field"] == field and fragment in detail["message"], detail
    assert client.get("/api/v1/sweeps").json()["total"] == 0
    assert client.get("/api/v1/simulations").json()["total"] == 0


def test_a_bad_sweep_point_names_the_point(client) -> None:
    response = client.post("/api/v1/sweeps", json={"base": SMALL,
                                                   "vary": {"C_cr_ratio": [0.5, 2.0]}})
    assert response.status_code == 422
    error = response.json()["detail"][0]
    assert error["loc"][:3] == ["body", "vary", "point 1: {'C_cr_ratio': 2.0}"]
    assert client.get("/api/v1/simulations").json()["total"] == 0


def _outside(row: dict) -> list:
    """Values just outside a parameter's documented range (and of the wrong type)."""
    bad = []
    if row["minimum"] is not None:
        low = row["minimum"]
        bad.append(low if row["exclusive_minimum"] else (low - 1 if row["type"] == "int"
                                                         else low - abs(low) * 0.5 - 1e-9))
    if row["maximum"] is not None:
        bad.append(row["maximum"] + 1 if row["type"] == "int" else row["maximum"] * 2 + 1)
    if row["type"] in ("float", "int", "bool"):
        bad.append("not a number" if row["type"] != "bool" else "perhaps")
    return bad


def test_every_parameter_out_of_its_range_is_a_422_naming_it(client) -> None:
    table = client.get("/api/v1/simulations/parameters").json()
    checked = 0
    for row in table:
        for value in _outside(row):
            response = client.post("/api/v1/simulations/estimate",
                                   json={"parameters": {**SMALL, row["name"]: value}})
            assert response.status_code == 422, (row["name"], value, response.text)
            locs = [e["loc"] for e in response.json()["detail"]]
            assert ["body", "parameters", row["name"]] in locs, (row["name"], value, locs)
            checked += 1
    assert checked > 60  # every ranged parameter, both ends, and its type


def test_literal_paths_beside_ids_answer_405_for_other_methods(client) -> None:
    """GET /simulations/estimate is not GET /simulations/{id} with a bad id (the fuzzer)."""
    for path in ("/api/v1/simulations/estimate", "/api/v1/experiments/preview"):
        response = client.get(path)
        assert response.status_code == 405, (path, response.text)
        assert response.headers["allow"] == "POST"
    assert client.get("/api/v1/simulations/parameters").status_code == 200


def test_a_run_by_its_dimensionless_groups_gets_the_dimensional_values(client) -> None:
    groups = {"Re": 0.5, "Pe": 300.0, "V_cr_over_U": 10.0, "S_over_dx": 12, "nx": 1,
              "t_end": 0.5}
    response = client.post("/api/v1/simulations", json={
        "name": "groups run", "notes": "coarse", "groups": groups})
    assert response.status_code == 202, response.text
    sim = response.json()["simulation"]
    p = sim["parameters"]
    U = 0.5 * (p["mu"] / p["rho0"]) / p["D"]          # Re = U D / nu
    assert p["drive"] == "rate" and p["Re"] == 0.5
    assert p["D"] / p["S"] == pytest.approx(0.8)
    assert p["Dc"] == pytest.approx(U * p["D"] / 300.0)     # Pe = U D / Dc
    assert p["V_cr"] == pytest.approx(10.0 * U)
    assert p["t_end"] == pytest.approx(0.5 * p["S"] / U)   # t_end given in S / U
    assert sim["name"] == "groups run" and sim["notes"] == "coarse"
    assert sim["groups"]["V_cr_over_U"] == 10.0
    assert sim["dimensionless_groups"]["Re"] == pytest.approx(0.5)
    listed = client.get("/api/v1/simulations").json()["items"]
    assert listed[0]["name"] == "groups run"


def test_groups_and_parameters_together_are_refused(client) -> None:
    response = client.post("/api/v1/simulations/estimate", json={
        "groups": {"Re": 0.5}, "parameters": {"nx": 1}})
    assert response.status_code == 422
    assert "either parameters or groups" in response.text
    response = client.post("/api/v1/simulations/estimate", json={"groups": {"Re": -1}})
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"][-1] == "Re"


def test_cli_file_round_trip_through_the_api(client, tmp_path) -> None:
    """A CLI config (with its CLI-only keys) is accepted as it is; the run's parameters come
    back as the file the CLI reads, giving the same configuration."""
    cli = {**SMALL, "checkpoint_every": 500, "threads": 2, "drive": "rate", "U": 2e-3}
    response = client.post("/api/v1/simulations", json={"parameters": cli})
    assert response.status_code == 202, response.text
    body = response.json()
    assert body["ignored_fields"] == ["checkpoint_every", "threads"]
    sim = body["simulation"]
    text = client.get(f"/api/v1/simulations/{sim['id']}/config.toml")
    assert text.status_code == 200
    assert text.headers["content-type"].startswith("application/toml")
    path = tmp_path / "run.toml"
    path.write_text(text.text)
    cfg = SPHConfig.from_file(path)
    expected = {k: v for k, v in sim["parameters"].items() if v is not None}
    assert {k: getattr(cfg, k) for k in expected} == expected


COARSE_GROUPS = {"S_over_dx": 12, "nx": 1, "t_end": 0.5}


def test_a_sweep_over_groups_is_the_design_chart_request(client) -> None:
    response = client.post("/api/v1/sweeps", json={
        "name": "design chart", "base_groups": COARSE_GROUPS,
        "vary": {"V_cr_over_U": [2.0, 4.0, 8.0], "C_cr_ratio": [0.3, 0.6]}})
    assert response.status_code == 202, response.text
    sweep = response.json()
    assert sweep["by_groups"] and sweep["n_points"] == 6
    for point in sweep["points"]:
        # every run holds its own group values (the a-priori groups before it has run)
        assert point["groups"]["V_cr_over_U"] == pytest.approx(point["values"]["V_cr_over_U"])
        assert point["groups"]["C_cr_ratio"] == pytest.approx(point["values"]["C_cr_ratio"])
        assert point["tau_dimensionless"] is None           # not run yet
    runs = client.get("/api/v1/simulations", params={"sweep_id": sweep["id"]}).json()["items"]
    assert all(r["groups"]["S_over_dx"] == 12 for r in runs)
    assert all(r["parameters"]["drive"] == "rate" for r in runs)


@pytest.mark.parametrize(("body", "fragment"), [
    ({"base_groups": COARSE_GROUPS, "vary": {"V_cr": [1e-3]}}, "cannot be varied"),
    ({"base_groups": COARSE_GROUPS, "base": SMALL, "vary": {"Re": [0.1]}}, "not both"),
    ({"base_groups": COARSE_GROUPS, "vary": {"D_over_S": [0.5, 1.2]}}, "point 1"),
])
def test_bad_group_sweeps_are_422_and_store_nothing(client, body, fragment) -> None:
    response = client.post("/api/v1/sweeps", json=body)
    assert response.status_code == 422, response.text
    assert fragment in response.text
    assert client.get("/api/v1/sweeps").json()["total"] == 0
    assert client.get("/api/v1/simulations").json()["total"] == 0


def _post_example(client, filename: str, name: str) -> dict:
    """POST a shipped run file from examples/sph/ as it is; the stored simulation."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "sph" / filename
    with path.open("rb") as fh:
        response = client.post("/api/v1/simulations/from-file",
                               files={"file": (filename, fh, "application/toml")},
                               data={"name": name})
    assert response.status_code == 202, response.text
    return response.json()["simulation"]


def test_the_shipped_figure7_file_is_accepted_as_it_is(client) -> None:
    sim = _post_example(client, "paper_figure7.toml", "figure 7")
    assert sim["name"] == "figure 7" and sim["groups"]["S_over_dx"] == 60
    assert sim["parameters"]["drive"] == "rate" and sim["parameters"]["nx"] == 4
    bad = client.post("/api/v1/simulations/from-file",
                      files={"file": ("x.toml", b"[sph]\nnx = 0\n", "application/toml")})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"][:3] == ["file", "parameters", "nx"]
    broken = client.post("/api/v1/simulations/from-file",
                         files={"file": ("x.toml", b"[sph\n", "application/toml")})
    assert broken.status_code == 422 and "not a TOML" in broken.text


def test_the_shipped_steady_permeability_file_is_accepted_as_it_is(client) -> None:
    p = _post_example(client, "steady_permeability.toml", "cell K")["parameters"]
    assert (p["drive"], p["wall_condition"], p["integrator"]) == ("rate", "surface", "verlet")
    assert p["stop_when_steady"] is True and p["deposition"] is False


def test_a_paired_run_is_costed_for_both_lattices(client) -> None:
    """``lattice_pair`` steps two lattices: the estimate counts both (the lattices at dx/8
    and 3dx/8 hold different numbers of particles), and a pair where it does not apply is a
    422 that names the field."""
    from worker.sph.geometry import PAIR_OFFSETS, build_geometry
    from worker.sph.presets import steady_permeability

    cfg = steady_permeability()
    paired = cfg.to_dict()
    single = {**paired, "lattice_pair": False}
    counts = [build_geometry(cfg, offset).n_total for offset in PAIR_OFFSETS]
    for parameters, expected in ((paired, sum(counts)), (single, build_geometry(cfg).n_total)):
        response = client.post("/api/v1/simulations/estimate", json={"parameters": parameters})
        assert response.status_code == 200, response.text
        assert response.json()["estimate"]["n_particles"] == expected
    bad = client.post("/api/v1/simulations/estimate",
                      json={"parameters": {**paired, "deposition": True}})
    assert bad.status_code == 422 and "lattice_pair" in bad.text, bad.text


def test_the_estimate_works_for_groups(client) -> None:
    from worker.sph.similarity import SimilaritySpec

    groups = {"Re": 1.0, "S_over_dx": 20, "t_end": 2.0}
    response = client.post("/api/v1/simulations/estimate", json={"groups": groups})
    assert response.status_code == 200, response.text
    estimate = response.json()["estimate"]
    spec = SimilaritySpec(**{k: v for k, v in groups.items()})
    report = spec.report()
    spin_steps = math.ceil(spec.spinup * spec.time_scale / report["dt"] - 1e-9)
    run_steps = math.ceil(spec.t_end * spec.time_scale / report["dt"] - 1e-9)
    assert estimate["n_steps"] == spin_steps + run_steps
    assert estimate["dt_s"] == pytest.approx(report["dt"])
    assert estimate["dimensionless_groups"]["V_cr_over_U"] == pytest.approx(spec.V_cr_over_U)


# --- 3-D runs (issue 17) --------------------------------------------------------------------
CELL_3D = {"geometry": "sc", "solid_fraction": 0.125, "L": 1.0e-4, "spacings": 10}


def test_the_3d_parameter_table_has_its_own_defaults(client) -> None:
    from worker.sph.solver3d import Config3D

    rows = client.get("/api/v1/simulations/parameters", params={"dimension": 3}).json()
    table = {row["name"]: row for row in rows}
    defaults = Config3D()
    for name in ("geometry", "solid_fraction", "L", "n_beads", "porosity", "mu", "Cr"):
        assert table[name]["default"] == getattr(defaults, name), name
    assert table["g"]["default"] is None and table["t_end"]["default"] is None  # sized
    assert table["geometry"]["choices"] == ["sc", "bcc", "fcc", "random", "channel"]
    assert table["spacings"]["type"] == "int | null" and table["L"]["unit"] == "m"
    assert "D" not in table   # the 2-D grain, not a 3-D field


def test_a_3d_estimate_counts_the_packs_particles_and_sizes_the_drive(client) -> None:
    from worker.sph.solver3d import Config3D, Solver3D

    response = client.post("/api/v1/simulations/estimate",
                           json={"dimension": 3, "parameters_3d": CELL_3D})
    assert response.status_code == 200, response.text
    body = response.json()
    p = body["parameters"]
    assert p["dimension"] == 3 and p["g"] > 0 and p["t_end"] > 0   # resolved, stored so
    solver = Solver3D(Config3D(**{k: v for k, v in p.items()
                                  if k not in ("dimension", "snapshot_times")}))
    estimate = body["estimate"]
    assert estimate["n_particles"] == solver.geom.n_total
    assert estimate["n_steps"] == math.ceil(p["t_end"] / solver.dt - 1e-9)
    groups = estimate["dimensionless_groups"]
    assert groups["spacings_per_side"] == pytest.approx(10)
    a = (3 * 0.125 / (4 * math.pi)) ** (1 / 3)          # sphere radius over L
    assert groups["throat_spacings"] == pytest.approx(10 * (1 - 2 * a))
    assert "Re" not in groups          # a steady run has no deposition groups
    assert groups["g_L_over_c2"] <= 0.003 * (1 + 1e-9)   # the sizing rule's bound
    # a = 0.31 L is 3.1 spacings at 10 per side: flagged as unresolved, not at 16
    assert len(estimate["warnings"]) == 1
    assert estimate["warnings"][0].startswith("the smallest sphere is 3.1 spacings in radius")
    finer = client.post("/api/v1/simulations/estimate", json={
        "dimension": 3, "parameters_3d": {**CELL_3D, "spacings": 16}}).json()
    assert finer["estimate"]["warnings"] == []


@pytest.mark.parametrize(("body", "loc", "fragment"), [
    ({"dimension": 3, "parameters_3d": {"solid_fraction": 0.8}},
     ["body", "parameters_3d", "solid_fraction"], "less than or equal to 0.74"),
    ({"dimension": 3, "parameters_3d": {"geometry": "random", "r_min": 2e-4, "r_max": 1e-4}},
     ["body", "parameters_3d"], "r_min must be in (0, r_max]"),
    ({"dimension": 3, "parameters_3d": {"D": 1e-4}}, ["body", "parameters_3d", "D"],
     "Extra inputs"),
    ({"dimension": 3, "parameters": {"D": 1e-4}}, ["body"], "parameters_3d"),
    ({"dimension": 3, "parameters_3d": {"geometry": "random", "n_beads": 201}},
     ["body", "parameters_3d", "n_beads"], "less than or equal to 200"),   # the pack's cost
    ({"parameters_3d": CELL_3D}, ["body"], "parameters_3d and groups_3d need dimension 3"),
    ({"groups_3d": {}}, ["body"], "need dimension 3"),
    ({"dimension": 3, "parameters_3d": CELL_3D, "groups_3d": {}}, ["body"],
     "either parameters_3d or groups_3d"),
    ({"dimension": 3, "groups_3d": {"Re": -1}}, ["body", "groups_3d", "Re"], "greater than 0"),
    ({"dimension": 3, "groups_3d": {"geometry": "channel"}}, ["body", "groups_3d", "geometry"],
     "'random'"),
    ({"dimension": 3, "groups_3d": {"solid_fraction": 0.6}}, ["body", "groups_3d"],
     "solid_fraction must be in (0, 0.5236)"),
    ({"dimension": 4}, ["body", "dimension"], "3"),
])
def test_bad_3d_requests_are_422_naming_the_field(client, body, loc, fragment) -> None:
    response = client.post("/api/v1/simulations", json=body)
    assert response.status_code == 422, response.text
    errors = response.json()["detail"]
    assert any(e["loc"][:len(loc)] == loc and fragment in e["msg"] for e in errors), errors


def test_a_3d_run_past_the_particle_limit_is_refused_before_the_lattice(client) -> None:
    response = client.post("/api/v1/simulations", json={
        "dimension": 3, "parameters_3d": {**CELL_3D, "spacings": 200}})
    assert response.status_code == 422, response.text
    assert response.json()["detail"]["field"] == "parameters_3d.spacings"


def test_a_3d_run_is_queued_found_again_and_its_file_round_trips(client) -> None:
    first = client.post("/api/v1/simulations", json={"dimension": 3, "parameters_3d": CELL_3D})
    assert first.status_code == 202, first.text
    sim = first.json()["simulation"]
    assert sim["dimension"] == 3 and sim["parameters"]["dimension"] == 3
    again = client.post("/api/v1/simulations", json={"dimension": 3, "parameters_3d": CELL_3D})
    assert again.status_code == 200 and again.json()["existing"]
    text = client.get(f"/api/v1/simulations/{sim['id']}/config.toml").text
    assert "[sph3d]" in text and "run3d" in text
    via_file = client.post("/api/v1/simulations/from-file",
                           files={"file": ("run.toml", text.encode(), "application/toml")})
    assert via_file.status_code == 200, via_file.text   # the same run, found by its parameters
    assert via_file.json()["simulation"]["id"] == sim["id"]
    rerun = client.post(f"/api/v1/simulations/{sim['id']}/rerun",
                        json={"changes": {"spacings": 12}})
    assert rerun.status_code == 202, rerun.text
    child = rerun.json()["simulation"]
    assert child["dimension"] == 3 and child["parent_id"] == sim["id"]
    assert child["parameters"]["spacings"] == 12


def test_a_3d_request_lays_its_lattice_once(client, monkeypatch) -> None:
    """Checking (the drive is sized from the particles), costing and storing a 3-D run each
    need its particles; the request builds them once (a random pack at the 200-bead cap
    takes about a second to lay)."""
    from worker.sph import simulation3d, solver3d

    built = []
    build = solver3d.build_geometry

    def counted(cfg):
        built.append(cfg)
        return build(cfg)

    monkeypatch.setattr(solver3d, "build_geometry", counted)
    monkeypatch.setattr(simulation3d, "build_geometry", counted)
    body = {"dimension": 3, "parameters_3d": {"geometry": "random", "n_beads": 8,
                                              "spacings": 12, "seed": 7}}
    response = client.post("/api/v1/simulations", json=body)
    assert response.status_code == 202, response.text
    assert len(built) == 1
    again = client.post("/api/v1/simulations", json=body)
    assert again.status_code == 200 and len(built) == 1


GROUPS_3D = {"geometry": "sc", "solid_fraction": 0.125, "spacings": 10, "Re": 0.5,
             "V_cr_over_U": 0.6, "t_end": 0.5, "spinup": 0.05, "snapshot_times": [0.25, 0.5]}


def test_a_3d_run_by_groups_is_the_spec_s_dimensional_run(client) -> None:
    """Groups in, the dimensional 3-D run out: what SimilaritySpec3D chooses (U = Re nu / d
    held by the rate drive, V_cr, Dc, times in units of L / U), stored with its groups, and
    its steps those of the spin-up and injection at the spec's step."""
    from worker.sph.similarity3d import SimilaritySpec3D

    spec = SimilaritySpec3D(**GROUPS_3D)
    response = client.post("/api/v1/simulations/estimate",
                           json={"dimension": 3, "groups_3d": GROUPS_3D})
    assert response.status_code == 200, response.text
    body = response.json()
    p, estimate = body["parameters"], body["estimate"]
    U = 0.5 * 1e-6 / 1.6e-4
    assert p["drive"] == "rate" and p["U"] == pytest.approx(U, rel=1e-12)
    assert p["deposition"] and p["reentrainment"] and p["V_cr"] == pytest.approx(0.6 * U)
    assert p["Dc"] == pytest.approx(U * 1.6e-4 / 200)
    T = p["L"] / U
    assert p["t_end"] == pytest.approx(0.5 * T) and p["spinup_time"] == pytest.approx(0.05 * T)
    assert p["snapshot_times"] == pytest.approx([0.25 * T, 0.5 * T])
    report = spec.report()
    assert estimate["dt_s"] == pytest.approx(report["dt"])
    shown = estimate["dimensionless_groups"]      # the groups read back from the parameters
    assert shown["Re"] == pytest.approx(0.5) and shown["Pe"] == pytest.approx(200.0)
    assert shown["V_cr_over_U"] == pytest.approx(0.6)
    steps = math.ceil(0.05 * T / report["dt"] - 1e-9) + math.ceil(0.5 * T / report["dt"] - 1e-9)
    assert abs(estimate["n_steps"] - steps) <= 1
    created = client.post("/api/v1/simulations", json={"dimension": 3, "groups_3d": GROUPS_3D})
    assert created.status_code == 202, created.text
    sim = created.json()["simulation"]
    assert sim["dimension"] == 3 and sim["groups"]["Re"] == 0.5
    assert sim["groups"]["V_cr_over_U"] == 0.6 and sim["parameters"]["U"] == pytest.approx(U)


def test_a_similarity3d_file_is_the_same_run_as_its_groups(client) -> None:
    """A ``[similarity3d]`` run file gives the run the same groups give over JSON (found
    again by its parameters); a file with both tables is refused naming the file."""
    first = client.post("/api/v1/simulations", json={"dimension": 3, "groups_3d": GROUPS_3D,
                                                     "new_run": True})
    assert first.status_code == 202, first.text
    lines = ["[similarity3d]"] + [f"{k} = {json.dumps(v)}" for k, v in GROUPS_3D.items()]
    text = "\n".join(lines) + "\n"
    via_file = client.post("/api/v1/simulations/from-file",
                           files={"file": ("run.toml", text.encode(), "application/toml")})
    assert via_file.status_code == 200, via_file.text
    assert via_file.json()["simulation"]["id"] == first.json()["simulation"]["id"]
    both = client.post("/api/v1/simulations/from-file", files={"file": (
        "run.toml", (text + "[sph3d]\nspacings = 10\n").encode(), "application/toml")})
    assert both.status_code == 422 and both.json()["detail"]["field"] == "file"


def test_a_bad_group_is_located_at_the_group(client) -> None:
    """A group out of its range is a 422 at ``body.groups.<name>`` (2-D) or
    ``body.groups_3d.<name>`` (3-D), not at the request."""
    for body, loc in (({"groups": {"Re": -1}}, ["body", "groups", "Re"]),
                      ({"dimension": 3, "groups_3d": {"Pe": 0}}, ["body", "groups_3d", "Pe"])):
        response = client.post("/api/v1/simulations/estimate", json=body)
        assert response.status_code == 422, response.text
        assert [e["loc"] for e in response.json()["detail"]] == [loc]
