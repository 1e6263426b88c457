"""A pore-scale run as a job, in-process on the real database: results stored and served,
cancellation keeps what was computed, claims keep two deliveries from running at once, the
watchdog requeues a job whose worker died, and the prediction reproduces (21)."""

from __future__ import annotations

import csv
import io
import threading
import time
from datetime import timedelta

import numpy as np
import pytest
from sqlalchemy import update

from backend.db.session import session_factory
from backend.db.tables import Job, Simulation, utcnow
from worker.job_lifecycle import claim, run_job
from worker.simulation_job import simulation_body
from worker.sph.config import SPHConfig
from worker.sph.postprocess import fit_single_cell
from worker.sph.simulation import run
from worker.watchdog import requeue_stale_jobs

SMALL = {"geometry": "array", "nx": 1, "ny": 1, "dx": 1.25e-5, "t_end": 2e-3,
         "spinup_time": 2e-4}


@pytest.fixture(autouse=True)
def _idle(idle_queue) -> None:
    """Runs are started in-process here; the queue is never consumed."""


@pytest.fixture
def fast(settings):
    """Settings with second-scale cadences so that a short run exercises all of them."""
    return settings.model_copy(update={
        "job_heartbeat_s": 0.2, "sph_progress_every_s": 0.05, "sph_series_flush_s": 0.1,
        "sph_checkpoint_every_s": 0.2, "job_stale_after_s": 2.0})


def submit(client, **changes) -> dict:
    response = client.post("/api/v1/simulations",
                           json={"parameters": {**SMALL, **changes}, "new_run": True})
    assert response.status_code == 202, response.text
    return response.json()["simulation"]


def test_a_run_stores_series_snapshots_summary_and_cell_fit(client, fast, tmp_path) -> None:
    sim = submit(client)
    run_job(sim["job_id"], simulation_body, node="test@here", settings=fast)
    done = client.get(f"/api/v1/simulations/{sim['id']}").json()
    assert done["status"] == "succeeded", done["error"]
    assert done["steps_done"] == done["n_steps"] and done["progress"] == 1.0
    # the run takes ceil(t_end / dt) steps: it ends within one step after t_end
    dt = done["estimate"]["dt_s"]
    assert SMALL["t_end"] - 1e-12 <= done["simulated_time_s"] < SMALL["t_end"] + dt
    assert done["particle_steps_per_s"] > 0 and done["provenance"]["numpy"]
    assert done["resumed_from_steps"] == [] and done["deliveries"] == 1

    # The stored series is the solver's, bit for bit (the same run made directly).
    reference = run({**SMALL, "snapshot_times": done["parameters"]["snapshot_times"]}, tmp_path)
    series = client.get(f"/api/v1/simulations/{sim['id']}/series").json()
    assert series["columns"] == list(reference.series)
    for name, values in reference.series.items():
        np.testing.assert_array_equal(np.array(series["data"][name], dtype=float), values)
    text = client.get(f"/api/v1/simulations/{sim['id']}/series", params={"format": "csv"}).text
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == list(reference.series) and len(rows) == 1 + reference.series["t"].size

    snapshots = client.get(f"/api/v1/simulations/{sim['id']}/snapshots").json()
    assert [s["index"] for s in snapshots] == list(range(11))
    # Each snapshot is taken at the first step on or after its requested time.
    dt = done["estimate"]["dt_s"]
    for snap, wanted in zip(snapshots, done["parameters"]["snapshot_times"]):
        assert wanted - 1e-12 <= snap["t"] < wanted + dt
    full = client.get(snapshots[-1]["url"], params={"velocity": True}).json()
    assert full["n_total"] == done["n_particles"] == full["n_returned"]
    assert set(full["fields"]) == {"x", "y", "kind", "c_ratio", "speed", "vx", "vy"}
    assert np.allclose(np.hypot(full["fields"]["vx"], full["fields"]["vy"]),
                       full["fields"]["speed"], rtol=1e-5)  # float32 on the wire
    assert 0 <= min(full["fields"]["x"]) and max(full["fields"]["x"]) < full["Lx"]
    # The solid to draw: the one grain of the 1 x 1 array, holding every wall particle.
    cfg = SPHConfig.from_dict(done["parameters"])
    assert full["solid"] == {"geometry": "array", "plates": [],
                             "grains": [{"x": cfg.S / 2, "y": cfg.S / 2, "radius": cfg.D / 2}]}
    kind, x, y = (np.array(full["fields"][k]) for k in ("kind", "x", "y"))
    walls = kind == 1
    assert walls.any() and (np.hypot(x[walls] - cfg.S / 2, y[walls] - cfg.S / 2)
                            <= cfg.D / 2 * (1 + 1e-6)).all()
    few = client.get(snapshots[-1]["url"], params={"max_particles": 50}).json()
    assert few["n_returned"] == 50 and set(few["fields"]) == {"x", "y", "kind", "c_ratio",
                                                             "speed"}

    with session_factory()() as session:
        stored = session.get(Simulation, sim["id"])
        assert stored.summary["n_fluid"] == reference.summary["n_fluid"]
        assert stored.cell_fit is not None  # success, or the reason it could not be made


def test_cancel_while_running_keeps_what_was_computed(client, fast) -> None:
    sim = submit(client, t_end=0.5)  # far longer than the test waits

    def cancel_once_it_runs() -> None:
        # Cancel when the run has made progress, however fast the solver is.
        for _ in range(600):
            if client.get(f"/api/v1/simulations/{sim['id']}").json()["steps_done"] > 0:
                break
            time.sleep(0.05)
        assert client.post(f"/api/v1/simulations/{sim['id']}/cancel").status_code == 200

    canceller = threading.Thread(target=cancel_once_it_runs)
    canceller.start()
    run_job(sim["job_id"], simulation_body, settings=fast)
    canceller.join()
    done = client.get(f"/api/v1/simulations/{sim['id']}").json()
    assert done["status"] == "cancelled", done
    assert 0 < done["steps_done"] < done["n_steps"]
    assert done["checkpoint_step"] == done["steps_done"]  # the cancel wrote a checkpoint
    assert "cancelled at step" in done["progress_message"]
    series = client.get(f"/api/v1/simulations/{sim['id']}/series").json()
    assert 0 < series["n_samples"] and series["data"]["t"][-1] < 0.5


def test_a_live_claim_turns_a_second_delivery_away(client, fast, db_session) -> None:
    sim = submit(client)
    assert claim(db_session, fast, sim["job_id"], "first@host") is not None
    ran = []
    run_job(sim["job_id"], lambda ctx: ran.append(1), node="second@host", settings=fast)
    assert ran == []  # the first delivery's heartbeat is fresh
    db_session.execute(update(Job).where(Job.id == sim["job_id"])
                       .values(heartbeat_at=utcnow() - timedelta(seconds=10)))
    db_session.commit()
    run_job(sim["job_id"], lambda ctx: ran.append(1), node="second@host", settings=fast)
    assert ran == [1]  # stale: the second delivery took it over
    db_session.expire_all()
    job = db_session.get(Job, sim["job_id"])
    assert job.status == "succeeded" and job.deliveries == 2
    assert job.worker_hostname == "second@host"


def test_a_delivery_that_lost_its_claim_stops_without_finishing(client, fast) -> None:
    sim = submit(client)

    def body(ctx) -> None:
        with session_factory()() as other:  # another worker claims the job meanwhile
            other.execute(update(Job).where(Job.id == ctx.job.id).values(claim_token="x" * 32))
            other.commit()
        ctx.progress(0.5, "never written")

    run_job(sim["job_id"], body, settings=fast)
    with session_factory()() as session:
        job = session.get(Job, sim["job_id"])
        assert job.status == "running" and job.claim_token == "x" * 32
        assert job.progress_message != "never written"


def test_watchdog_requeues_a_silent_job_and_fails_it_past_the_cap(client, fast,
                                                                  db_session) -> None:
    sim = submit(client)
    old = utcnow() - timedelta(seconds=30)
    db_session.execute(update(Job).where(Job.id == sim["job_id"]).values(
        status="running", heartbeat_at=old, deliveries=1, worker_hostname="dead@host",
        progress=0.4, progress_message="step 40"))
    db_session.commit()
    assert requeue_stale_jobs(db_session, fast) == [sim["job_id"]]
    db_session.expire_all()
    job = db_session.get(Job, sim["job_id"])
    assert job.status == "queued" and "dead@host" in job.progress_message
    assert requeue_stale_jobs(db_session, fast) == []  # queued jobs are left alone

    db_session.execute(update(Job).where(Job.id == sim["job_id"]).values(
        status="running", heartbeat_at=old, deliveries=fast.job_max_deliveries,
        progress_message="step 40"))
    db_session.commit()
    assert requeue_stale_jobs(db_session, fast) == []
    db_session.expire_all()
    job = db_session.get(Job, sim["job_id"])
    assert job.status == "failed"
    assert "stopped heartbeating" in job.error and "last progress: 40% (step 40)" in job.error


def test_prediction_is_the_slim_tube_curve_21_from_the_cell_fit(client, db_session) -> None:
    """A cell fit of an exact (15) curve, up-scaled with (21) and the experiment's T, gives
    back a noise-free slim-tube log made with (21) and the same K_fin/K_init and tau.

    Tolerances: the cell fit recovers K_fin/K_init and tau to ~1e-4 relative from a
    noise-free curve; the log's pressures are written with 5 decimals of psi, so K/K0 carries
    ~1e-5 rounding. Hence 1e-3 on the curve and 1 % on a fitted T.
    """
    import json

    from tests.synthetic import metadata_for, slim_tube_log
    from worker.models import single_cell

    raw, truth = slim_tube_log(n_points=300, noise=0.0)
    t_cell = np.linspace(0, 4 * truth.tau_s, 400)
    report = fit_single_cell(t_cell, single_cell(t_cell, truth.k_fin_ratio, truth.tau_s),
                             free=[])
    assert report["success"]
    sim = submit(client)
    db_session.execute(update(Simulation).where(Simulation.id == sim["id"])
                       .values(cell_fit=report))
    db_session.commit()
    experiment = client.post("/api/v1/experiments", files={"file": ("l.csv", raw)},
                             data={"metadata": json.dumps(metadata_for(truth))}).json()
    url = f"/api/v1/simulations/{sim['id']}/prediction"

    fixed = client.get(url, params={"experiment": experiment["id"]})
    assert fixed.status_code == 200, fixed.text
    body = fixed.json()
    assert body["T_mode"] == "fixed" and body["T_ci95"] is None
    assert body["T_s"] == pytest.approx(truth.T_s, rel=0.01)  # one pore volume injected
    assert body["k_fin_over_k_init"] == pytest.approx(truth.k_fin_ratio, rel=1e-3)
    measured = np.array(body["measured"]["k_over_k0"])
    predicted = np.array(body["predicted"]["k_over_k0"])
    assert measured.size == predicted.size == 300
    assert np.max(np.abs(predicted - measured)) < 1e-3 and body["rmse"] < 1e-3
    assert measured.min() < 0.5  # the curve does fall: the comparison is not trivial

    fitted = client.get(url, params={"experiment": experiment["id"], "T": "fit"}).json()
    assert fitted["T_s"] == pytest.approx(truth.T_s, rel=0.01)
    low, high = fitted["T_ci95"]
    assert low <= fitted["T_s"] <= high
    assert client.get(url, params={"experiment": 987654}).status_code == 404


def test_time_limits_follow_the_estimate_and_a_soft_limit_fails_with_progress(
        client, settings, fast, db_session) -> None:
    from celery.exceptions import SoftTimeLimitExceeded

    sim = submit(client)
    job = db_session.get(Job, sim["job_id"])
    expected_s = sim["estimate"]["expected_minutes"] * 60
    soft = max(settings.sph_time_limit_min_s,
               settings.sph_time_limit_factor * expected_s + 120)
    assert job.task_options == {"soft_time_limit": round(soft), "time_limit": round(soft) + 60}

    def body(ctx) -> None:
        ctx.progress(0.37, "step 370 of 1000")
        raise SoftTimeLimitExceeded()  # what Celery raises in the task at the soft limit

    run_job(sim["job_id"], body, settings=fast)
    failed = client.get(f"/api/v1/simulations/{sim['id']}").json()
    assert failed["status"] == "failed"
    assert failed["error"].startswith("SoftTimeLimitExceeded")
    assert "last progress: 37% (step 370 of 1000)" in failed["error"]
    assert "Traceback" in failed["error"]


def test_only_the_newest_checkpoints_are_kept(client, fast, settings) -> None:
    """A checkpoint every 10 ms of wall time writes many in this sub-second run (with the
    0.2 s cadence a quick machine could finish before the first one); two are kept, and they
    are the newest."""
    sim = submit(client, t_end=1e-2)
    run_job(sim["job_id"], simulation_body,
            settings=fast.model_copy(update={"sph_checkpoint_every_s": 0.01}))
    with session_factory()() as session:
        row = session.get(Simulation, sim["id"])
        folder = settings.results_path / row.results_path
        n_steps = row.n_steps
    assert folder.name.startswith(f"{sim['id']}-")  # unique even if ids are reused
    folder = folder / "checkpoints"
    kept = sorted(p.name for p in folder.glob("ckpt_*.npz"))
    assert len(kept) == 2, kept
    steps = [int(name.removeprefix("ckpt_").removesuffix(".npz")) for name in kept]
    assert steps[0] > n_steps // 2, (steps, n_steps)


def test_a_3d_deposition_run_gets_its_cell_fit_and_a_slim_tube_prediction(client, fast) -> None:
    """A coarse 3-D deposition run (simple-cubic cell, 12 spacings, constant rate U = 0.02 c,
    V_cr / U = 0.5; 1,720 particles, 200 steps of spin-up and 1,800 of injection) as a job:
    K falls once deposits form, (15) is fitted to its K(t)/K_init as for a 2-D run, and the
    prediction endpoint up-scales that fit with (21) against an experiment's log."""
    import json

    from tests.synthetic import metadata_for, slim_tube_log
    from worker.sph.simulation3d import config_3d, resolve_parameters_3d
    from worker.sph.solver3d import Solver3D, build_geometry, matched_sound_speed

    cell = {"geometry": "sc", "solid_fraction": 0.125, "L": 1.0e-4, "spacings": 12,
            "drive": "rate", "U": 1.0, "deposition": True, "g": 1.0, "t_end": 1.0}
    cfg = config_3d(resolve_parameters_3d(cell))
    U = 0.02 * matched_sound_speed(cfg, build_geometry(cfg))
    dt = Solver3D(config_3d(resolve_parameters_3d({**cell, "U": U}))).dt
    parameters = {**cell, "U": U, "V_cr": 0.5 * U, "g": U * 1e-6 / 4.3e-10,
                  "spinup_time": 200 * dt, "t_end": 1800 * dt, "sample_every": 20}
    response = client.post("/api/v1/simulations", json={
        "dimension": 3, "parameters_3d": parameters, "new_run": True})
    assert response.status_code == 202, response.text
    sim = response.json()["simulation"]
    run_job(sim["job_id"], simulation_body, node="test@here", settings=fast)
    done = client.get(f"/api/v1/simulations/{sim['id']}").json()
    assert done["status"] == "succeeded", done["error"]
    assert done["steps_done"] == done["n_steps"] == 2000   # the estimate counts as the run
    summary = done["summary"]
    assert summary["deposits"] > 0 and summary["K_final"] < summary["K_init"]
    series = client.get(f"/api/v1/simulations/{sim['id']}/series").json()["data"]
    assert series["K_ratio"][-1] == pytest.approx(summary["K_final"] / summary["K_init"])
    fit = client.get(f"/api/v1/simulations/{sim['id']}/cell-fit")
    assert fit.status_code == 200, fit.text
    k_fin = fit.json()["k_fin_over_k_init"]["value"]
    assert 0 < k_fin < 1
    assert fit.json()["time_scale_s"] == pytest.approx(1.0e-4 / U)   # L / U, the cube's

    raw, truth = slim_tube_log(n_points=200, noise=0.0)
    experiment = client.post("/api/v1/experiments", files={"file": ("l.csv", raw)},
                             data={"metadata": json.dumps(metadata_for(truth))}).json()
    prediction = client.get(f"/api/v1/simulations/{sim['id']}/prediction",
                            params={"experiment": experiment["id"]})
    assert prediction.status_code == 200, prediction.text
    body = prediction.json()
    assert body["k_fin_over_k_init"] == pytest.approx(k_fin)
    assert len(body["predicted"]["k_over_k0"]) == 200


def test_a_3d_run_by_groups_is_fitted_in_units_of_l_over_u(client, fast) -> None:
    """A 3-D deposition run given by its groups (simple-cubic cell, 10 spacings, Re = 1,
    0.4 L/U of injection after 0.1 of spin-up) as a job: it keeps its groups, the rate drive
    holds the U that Re gives once its start-up overshoot has decayed (within 3 % after the
    first 0.1 L/U of injection; measured 2.2 %, and 8.8 % at the peak of the overshoot in the
    spin-up), K falls (to 0.80 of K_init) and its cell fit's time unit is the spec's L / U."""
    from worker.sph.similarity3d import SimilaritySpec3D

    groups = {"geometry": "sc", "solid_fraction": 0.125, "spacings": 10, "Re": 1.0,
              "V_cr_over_U": 0.6, "t_end": 0.4, "spinup": 0.1}
    spec = SimilaritySpec3D(**groups)
    response = client.post("/api/v1/simulations", json={
        "dimension": 3, "groups_3d": groups, "new_run": True})
    assert response.status_code == 202, response.text
    sim = response.json()["simulation"]
    run_job(sim["job_id"], simulation_body, node="test@here", settings=fast)
    done = client.get(f"/api/v1/simulations/{sim['id']}").json()
    assert done["status"] == "succeeded", done["error"]
    assert done["groups"]["Re"] == 1.0 and done["groups"]["spacings"] == 10
    assert done["summary"]["time_scale_s"] == pytest.approx(spec.time_scale, rel=1e-9)
    series = client.get(f"/api/v1/simulations/{sim['id']}/series").json()["data"]
    settled = [u for t, u in zip(series["t"], series["U"], strict=True)
               if t > 0.1 * spec.time_scale]
    assert max(abs(u / spec.U - 1) for u in settled) < 0.03
    assert done["summary"]["K_final"] < 0.9 * done["summary"]["K_init"]
    fit = client.get(f"/api/v1/simulations/{sim['id']}/cell-fit")
    assert fit.status_code == 200, fit.text
    assert fit.json()["time_scale_s"] == pytest.approx(spec.time_scale, rel=1e-9)
