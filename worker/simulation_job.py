"""The pore-scale run as a job: resume from the last checkpoint, report, store the results.

Wall-clock cadences come from the settings: progress (fraction, simulated time, speed) about
every ``sph_progress_every_s``, the series so far every ``sph_series_flush_s``, a checkpoint
every ``sph_checkpoint_every_s``. Snapshots and checkpoints are files under the run's folder in
the results directory; the database gets their metadata, the series and the cell fit.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy import select, update

from backend.db import series_store
from backend.db.tables import Job, Simulation, SimulationSnapshot
from worker.job_lifecycle import JobCancelled, JobContext
from worker.sph.checkpoint import load_checkpoint
from worker.sph.config import SPHConfig
from worker.sph.diagnostics import SeriesMean, SeriesRecorder
from worker.sph.kernel import KIND_DEPOSIT
from worker.sph.postprocess import fit_single_cell
from worker.sph.simulation import json_safe, run
from worker.sph.simulation3d import Recorder3D, is_3d, load_checkpoint_3d, run_3d

log = logging.getLogger(__name__)


def run_folder(ctx: JobContext, sim: Simulation) -> Path:
    return ctx.settings.results_path / sim.results_path


def latest_checkpoint(folder: Path, dimension: int = 2) -> Path | None:
    """The newest readable checkpoint (an unreadable one is skipped, not fatal)."""
    load = load_checkpoint_3d if dimension == 3 else load_checkpoint
    for path in sorted((folder / "checkpoints").glob("ckpt_*[0-9].npz"), reverse=True):
        try:
            load(path)
        except Exception:  # noqa: BLE001 - a damaged file: fall back to the one before
            log.warning("checkpoint %s is unreadable; trying the one before", path)
            continue
        return path
    return None


#: Checkpoints kept per run: the newest, and one before it in case the newest is damaged.
CHECKPOINTS_KEPT = 2


def prune_checkpoints(folder: Path, keep: int = CHECKPOINTS_KEPT) -> None:
    for path in sorted((folder / "checkpoints").glob("ckpt_*[0-9].npz"))[:-keep]:
        path.unlink(missing_ok=True)


class RunReporter:
    """The solver's callbacks: throttled progress and series writes, checkpoint cadence."""

    def __init__(self, ctx: JobContext, sim: Simulation) -> None:
        self.ctx, self.sim = ctx, sim
        settings = ctx.settings
        self.progress_every = settings.sph_progress_every_s
        self.series_every = settings.sph_series_flush_s
        self.checkpoint_every = settings.sph_checkpoint_every_s
        now = time.monotonic()
        self.last_progress = self.last_series = self.last_checkpoint = now
        self.step = sim.steps_done
        self.checkpoint_step: int | None = sim.checkpoint_step

    def progress(self, fraction: float, t: float, rate: float) -> None:
        self.step = round(fraction * self.sim.n_steps)
        self.ctx.check(cancel=False)  # a cancel is seen by should_cancel: checkpoint first
        if time.monotonic() - self.last_progress < self.progress_every and fraction < 1.0:
            return
        self.last_progress = time.monotonic()
        session = self.ctx.session
        session.execute(update(Job).where(Job.id == self.sim.job_id).values(
            progress=min(max(fraction, 0.0), 1.0),
            progress_message=f"step {self.step} of {self.sim.n_steps}, t = {t:.4g} s"))
        session.execute(update(Simulation).where(Simulation.id == self.sim.id).values(
            steps_done=self.step, simulated_time_s=t,
            particle_steps_per_s=rate if np.isfinite(rate) else None,
            checkpoint_step=self.checkpoint_step))
        register_snapshots(self.ctx, self.sim)
        session.commit()
        prune_checkpoints(run_folder(self.ctx, self.sim))

    def should_cancel(self) -> bool:
        return self.ctx.heartbeat is not None and self.ctx.heartbeat.cancel_requested

    def on_chunk(self, recorder: SeriesRecorder | SeriesMean | Recorder3D) -> bool:
        now = time.monotonic()
        if now - self.last_series >= self.series_every:
            self.last_series = now
            store_series(self.ctx, self.sim, recorder.as_dict())
            self.ctx.session.commit()
        if now - self.last_checkpoint >= self.checkpoint_every:
            self.last_checkpoint = now
            self.checkpoint_step = self.step
            return True
        return False


def store_series(ctx: JobContext, sim: Simulation, columns: dict[str, np.ndarray]) -> None:
    series_store.replace_simulation_series(ctx.session, sim.id, columns)


def register_snapshots(ctx: JobContext, sim: Simulation) -> None:
    """Add rows for snapshot files the run has written since the last look."""
    folder = run_folder(ctx, sim) / "snapshots"
    known = set(ctx.session.scalars(select(SimulationSnapshot.index)
                                    .where(SimulationSnapshot.simulation_id == sim.id)))
    for path in sorted(folder.glob("snap_*.npz")):
        index = int(path.stem.split("_")[1])
        if index in known:
            continue
        with np.load(path) as z:
            t, kind = float(z["t"]), z["kind"]
        ctx.session.add(SimulationSnapshot(
            simulation_id=sim.id, index=index, t=t, path=f"snapshots/{path.name}",
            n_particles=int(kind.size), deposits=int((kind == KIND_DEPOSIT).sum())))


def cell_fit(series: dict[str, np.ndarray]) -> dict[str, Any]:
    """Fit (15) to K(t)/K_init; a fit that cannot be made is recorded with its reason."""
    try:
        return fit_single_cell(series["t"], series["K_ratio"])
    except ValueError as exc:
        return {"success": False, "message": str(exc)}


def simulation_body(ctx: JobContext) -> None:
    session, settings = ctx.session, ctx.settings
    sim = session.scalars(select(Simulation).where(Simulation.job_id == ctx.job.id)).one()
    folder = run_folder(ctx, sim)
    folder.mkdir(parents=True, exist_ok=True)
    three_d = is_3d(sim.parameters)
    restart = latest_checkpoint(folder, 3 if three_d else 2)
    if restart is not None:
        step = int(restart.stem.split("_")[1])
        sim.resumed_from_steps = [*sim.resumed_from_steps, step]
        sim.checkpoint_step = step
        ctx.progress(ctx.job.progress, f"resuming from the checkpoint at step {step}")
    else:
        ctx.progress(0.0, "setting up the particles")
    # Chunks of about one progress interval, so progress and cancellation are seen in time.
    throughput = sim.estimate.get("throughput_particle_steps_per_s") or settings.sph_throughput
    chunk = int(min(max(throughput * settings.sph_progress_every_s / sim.n_particles, 1), 500))
    reporter = RunReporter(ctx, sim)
    if three_d:
        result = run_3d(sim.parameters, folder, restart_from=restart,
                        threads=settings.sph_threads, chunk_steps=chunk,
                        progress=reporter.progress, should_cancel=reporter.should_cancel,
                        on_chunk=reporter.on_chunk)
    else:
        cfg = SPHConfig.from_dict({**sim.parameters, "threads": settings.sph_threads,
                                   "chunk_steps": chunk, "checkpoint_every": 0})
        result = run(cfg, folder, restart_from=restart, progress=reporter.progress,
                     should_cancel=reporter.should_cancel, on_chunk=reporter.on_chunk)

    arrays = {c: np.asarray(v, dtype=float) for c, v in result.series.items()}
    series_store.replace_simulation_series(session, sim.id, arrays)
    register_snapshots(ctx, sim)
    sim.summary = json_safe(result.summary)
    sim.steps_done = result.state.step
    sim.simulated_time_s = float(arrays["t"][-1]) if arrays["t"].size else None
    sim.particle_steps_per_s = result.summary.get("particle_steps_per_second")
    if result.checkpoints:
        sim.checkpoint_step = int(result.checkpoints[-1].stem.split("_")[1])
    prune_checkpoints(folder)
    if result.status == "cancelled":
        session.commit()
        raise JobCancelled(f"cancelled at step {sim.steps_done} of {sim.n_steps}; the series "
                           "and snapshots so far are kept")
    sim.cell_fit = json_safe(cell_fit(arrays))
    session.commit()
