"""Pore-scale runs on the real parts: PostgreSQL, Redis and Celery worker processes.

Each test sends its runs to a queue of its own, consumed only by the workers it starts, so
that it decides which worker runs what (and can kill it). The runs are coarse (a few hundred
particles) and a few seconds long.
"""

from __future__ import annotations

import os
import time
import uuid
from collections.abc import Iterator

import numpy as np
import pytest
from sqlalchemy import select

from backend.db.session import session_factory
from backend.db.tables import Job, Simulation
from tests.services import WorkerProcess
from worker.sph.simulation import run

pytestmark = pytest.mark.integration

# About 450 particles; 1 s of wall time is ~0.05 s of simulated time on an idle machine
# (2026-12-24: a 6e-2 s run took 1.1 s, inside one checkpoint interval).
SMALL = {"geometry": "array", "nx": 1, "ny": 1, "dx": 1e-5, "spinup_time": 2e-4}
FINAL = ("succeeded", "failed", "cancelled")


@pytest.fixture
def queue(real_services, migrated, settings, monkeypatch, tmp_path) -> Iterator[dict]:
    """A queue of this test's own: the app publishes to it; workers started with the
    returned environment consume it, with second-scale heartbeats and checkpoints."""
    from backend import queue as queue_module

    name = f"{settings.celery_queue}-sph-{uuid.uuid4().hex[:8]}"
    monkeypatch.setattr(queue_module, "_client", queue_module.make_celery(
        settings.model_copy(update={"celery_queue": name})))
    env = {**os.environ, "CELERY_QUEUE": name, "JOB_HEARTBEAT_S": "0.5",
           "JOB_STALE_AFTER_S": "3", "SPH_PROGRESS_EVERY_S": "0.2",
           "SPH_SERIES_FLUSH_S": "0.5", "SPH_CHECKPOINT_EVERY_S": "1"}
    workers: list[WorkerProcess] = []

    def start(node: str) -> WorkerProcess:
        process = WorkerProcess(tmp_path / f"{node}.log", f"{node}@%h", env=env)
        workers.append(process)
        process.wait_ready()
        return process

    yield {"start": start, "name": name}
    for process in workers:
        process.stop()


def submit(client, **changes) -> dict:
    response = client.post("/api/v1/simulations",
                           json={"parameters": {**SMALL, **changes}, "new_run": True})
    assert response.status_code == 202, response.text
    return response.json()["simulation"]


def wait_for(client, sim_id: int, predicate, timeout_s: float = 90.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        sim = client.get(f"/api/v1/simulations/{sim_id}").json()
        if predicate(sim):
            return sim
        if sim["status"] in FINAL:
            raise AssertionError(f"simulation {sim_id} ended before the condition: {sim}")
        time.sleep(0.1)
    raise AssertionError(f"simulation {sim_id}: condition not met in {timeout_s} s: {sim}")


def test_submit_poll_to_completion_and_read_results(client, queue) -> None:
    queue["start"]("sph1")
    sim = submit(client, t_end=1e-2)
    seen_running = []

    def done(s: dict) -> bool:
        if s["status"] == "running" and s["steps_done"] > 0:
            seen_running.append(s)
        return s["status"] in FINAL

    final = wait_for(client, sim["id"], done)
    assert final["status"] == "succeeded", final["error"]
    assert final["steps_done"] == final["n_steps"] and final["eta_s"] is None
    if seen_running:  # live progress: speed, simulated time and ETA while it ran
        live = seen_running[-1]
        assert live["particle_steps_per_s"] > 0 and live["eta_s"] is not None
        assert 0 < live["simulated_time_s"] < 1e-2 + live["estimate"]["dt_s"]
    series = client.get(f"/api/v1/simulations/{sim['id']}/series").json()
    # ceil(t_end / dt) steps: the last sample is at t_end or less than one step after it
    dt = client.get(f"/api/v1/simulations/{sim['id']}").json()["estimate"]["dt_s"]
    assert series["n_samples"] > 10 and 1e-2 - 1e-12 <= series["data"]["t"][-1] < 1e-2 + dt
    snapshots = client.get(f"/api/v1/simulations/{sim['id']}/snapshots").json()
    assert len(snapshots) == 11
    last = client.get(snapshots[-1]["url"]).json()
    assert last["n_total"] == final["n_particles"]
    assert final["provenance"]["package_version"]


def test_cancel_stops_a_running_run_within_seconds(client, queue) -> None:
    queue["start"]("sph1")
    sim = submit(client, t_end=0.5)
    wait_for(client, sim["id"], lambda s: s["status"] == "running" and s["steps_done"] > 0)
    asked = time.monotonic()
    assert client.post(f"/api/v1/simulations/{sim['id']}/cancel").status_code == 200
    final = wait_for(client, sim["id"], lambda s: s["status"] in FINAL, timeout_s=30)
    took = time.monotonic() - asked
    assert final["status"] == "cancelled" and took < 5.0, (final, took)
    assert 0 < final["steps_done"] < final["n_steps"]
    series = client.get(f"/api/v1/simulations/{sim['id']}/series").json()
    assert series["n_samples"] > 0  # what was computed is kept


def test_a_run_whose_worker_is_killed_resumes_from_its_checkpoint(client, queue,
                                                                 tmp_path) -> None:
    """SIGKILL the worker (and its pool process) mid-run; another worker detects the silent
    job, resumes it from the last checkpoint and finishes with the uninterrupted series."""
    first = queue["start"]("doomed")
    # several seconds even on a fast, idle machine: the kill must land between the first
    # checkpoint (1 s of wall time in) and the end
    sim = submit(client, t_end=0.3)
    mid = wait_for(client, sim["id"], lambda s: (s["checkpoint_step"] or 0) > 0
                   and s["progress"] > 0.2, timeout_s=120)
    first.kill()
    assert mid["status"] == "running" and mid["progress"] < 1.0
    queue["start"]("rescuer")
    final = wait_for(client, sim["id"], lambda s: s["status"] in FINAL, timeout_s=180)
    assert final["status"] == "succeeded", final["error"]
    assert final["deliveries"] == 2
    assert len(final["resumed_from_steps"]) == 1
    resumed_at = final["resumed_from_steps"][0]
    assert 0 < resumed_at < final["n_steps"]  # not from zero

    reference = run({**final["parameters"]}, tmp_path / "uninterrupted")
    series = client.get(f"/api/v1/simulations/{sim['id']}/series").json()
    for name, values in reference.series.items():
        np.testing.assert_array_equal(np.array(series["data"][name], dtype=float), values,
                                      err_msg=name)
    with session_factory()() as session:
        job = session.get(Job, final["job_id"])
        assert job.worker_hostname.startswith("rescuer@")


def test_a_sweep_is_shared_by_two_workers(client, queue) -> None:
    queue["start"]("left")
    queue["start"]("right")
    response = client.post("/api/v1/sweeps", json={
        "base": {**SMALL, "t_end": 2e-2}, "vary": {"V_cr": [1e-4, 2e-4], "C_cr_ratio": [0.3, 0.6]}})
    assert response.status_code == 202, response.text
    sweep = response.json()
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        summary = client.get(f"/api/v1/sweeps/{sweep['id']}").json()
        if sum(summary["status_counts"].get(s, 0) for s in FINAL) == 4:
            break
        time.sleep(0.2)
    assert summary["status_counts"] == {"succeeded": 4}, summary
    ids = [p["simulation_id"] for p in summary["points"]]
    with session_factory()() as session:
        nodes = set(session.scalars(select(Job.worker_hostname)
                                    .join(Simulation, Simulation.job_id == Job.id)
                                    .where(Simulation.id.in_(ids))))
    assert {n.split("@")[0] for n in nodes} == {"left", "right"}, nodes


def test_a_paired_lattice_run_through_the_api_on_the_real_worker(client, queue) -> None:
    """A steady permeability on two lattices (``lattice_pair``, S/dx = 25): the worker steps
    both, stores their mean series with its K_half_difference column, and the summary gives
    each lattice's K, whose mean is the run's; the run's particle count is both lattices'."""
    queue["start"]("pair")
    sim = submit(client, wall_condition="surface", density_diffusion="antuono",
                 deposition=False, inject=False, drive="rate", Re=0.01, t_end=2e-2,
                 stop_when_steady=True, steady_tolerance=0.005, lattice_pair=True)
    final = wait_for(client, sim["id"], lambda s: s["status"] in FINAL, timeout_s=180)
    assert final["status"] == "succeeded", final["error"]
    summary = final["summary"]
    assert summary["steady"]["reached"]
    pair = summary["lattice_pair"]
    assert pair["offsets"] == [0.125, 0.375]
    assert summary["K_final"] == pytest.approx(sum(pair["K_final"]) / 2, rel=1e-12)
    assert final["n_particles"] == sum(g["n_total"] for g in pair["geometry"])
    series = client.get(f"/api/v1/simulations/{sim['id']}/series").json()["data"]
    assert series["K"][-1] == pytest.approx(summary["K_final"], rel=1e-12)
    assert series["K_half_difference"][-1] == pytest.approx(pair["K_half_difference"],
                                                            rel=1e-12)


def test_a_3d_run_through_the_api_on_the_real_worker(client, queue) -> None:
    """A coarse simple-cubic cell (c = 0.125, 10 spacings per side, about 1,000 particles)
    in steady mode, on a real worker: it stops levelled off, and its K, as Zick and Homsy's
    drag coefficient, is within 12 % of their 4.292 (the resolution's error: about -6 % at
    12 spacings, -4.5 % at 16, docs/sph3d.md). The series, the 3-D snapshots (with z and
    the sphere) and the run file come back through the API."""
    from worker.sph.sphere_array_drag import ZICK_HOMSY_SC

    queue["start"]("sph3d")
    response = client.post("/api/v1/simulations", json={
        "dimension": 3, "new_run": True, "parameters_3d": {
            "geometry": "sc", "solid_fraction": 0.125, "L": 1.0e-4, "spacings": 10,
            "stop_when_steady": True}})
    assert response.status_code == 202, response.text
    sim = response.json()["simulation"]
    final = wait_for(client, sim["id"], lambda s: s["status"] in FINAL, timeout_s=300)
    assert final["status"] == "succeeded", final["error"]
    summary = final["summary"]
    assert summary["dimension"] == 3 and summary["steady"]["reached"]
    assert summary["particle_steps_per_second"] > 0
    drag = summary["zick_homsy_drag"]
    assert abs(drag / ZICK_HOMSY_SC[0.125] - 1) < 0.12, drag
    series = client.get(f"/api/v1/simulations/{sim['id']}/series").json()
    assert series["data"]["K"][-1] == summary["K_final"]
    snapshots = client.get(f"/api/v1/simulations/{sim['id']}/snapshots").json()
    assert snapshots, "no snapshots"
    last = client.get(snapshots[-1]["url"], params={"velocity": True}).json()
    assert last["dimension"] == 3 and last["Lz"] == pytest.approx(1.0e-4)
    assert {"x", "y", "z", "vz"} <= set(last["fields"])
    assert last["n_total"] == final["n_particles"] == len(last["fields"]["z"])
    (sphere,) = last["solid"]["spheres"]
    assert sphere["radius"] == pytest.approx(
        (0.125 * 3 / (4 * np.pi)) ** (1 / 3) * 1.0e-4, rel=1e-9)
    text = client.get(f"/api/v1/simulations/{sim['id']}/config.toml").text
    assert text.splitlines()[2] == "[sph3d]"
