"""The run: time loop, outputs, checkpoints, progress and cancellation (no numerics here).

``run(config, out_dir)`` advances a :class:`~worker.sph.integrator.Solver` in chunks of
``chunk_steps`` steps; between chunks it calls ``progress(fraction, simulated_time,
particle_steps_per_second)`` and ``should_cancel()``. A cancelled run writes a checkpoint and
returns ``status == "cancelled"``; ``run(config, out_dir, restart_from=checkpoint)`` continues
it and produces the same series, snapshots and final state as an uninterrupted run.

Times in the series and snapshots are injection times: ``t = 0`` when injection starts, after
``spinup_time`` of flow establishment (negative during the spin-up).

A paired run (``lattice_pair``) steps two lattices of the same geometry in lock-step, offset
by ``dx/8`` and ``3 dx/8`` (:data:`~worker.sph.geometry.PAIR_OFFSETS`): its series is their
mean (:class:`~worker.sph.diagnostics.SeriesMean`), steady mode judges that mean, its
snapshots are the first lattice's, and one checkpoint holds both states.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numba
import numpy as np

from worker.sph.checkpoint import PARTNER_PREFIX, load_checkpoint, physics_mismatch, save_checkpoint
from worker.sph.config import SPHConfig, dimensionless_groups, gebart_square, warnings_for
from worker.sph.diagnostics import SeriesMean, SeriesRecorder
from worker.sph.geometry import PAIR_OFFSETS, build_geometry
from worker.sph.integrator import Solver, State
from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID
from worker.sph.similarity import config_from_file
from worker.sph.snapshots import write_series, write_snapshot
from worker.sph.steady import SteadyCriterion, SteadyVerdict

if TYPE_CHECKING:
    from worker.sph.solver3d import State3D

ProgressCallback = Callable[[float, float, float], None]
CancelCheck = Callable[[], bool]
#: Called after every chunk with the series so far; returns True to checkpoint now.
ChunkHook = Callable[[SeriesRecorder | SeriesMean], bool]


class RunUnstable(RuntimeError):
    """The state went non-finite: the run is stopped rather than continued on NaNs."""


@dataclass
class RunResult:
    status: str                          # "finished" or "cancelled"
    series: dict[str, np.ndarray]
    summary: dict[str, Any]
    state: State | State3D               # the 2-D run's or a 3-D run's (simulation3d)
    out_dir: Path | None
    checkpoints: list[Path] = field(default_factory=list)
    snapshots: list[Path] = field(default_factory=list)


def json_safe(obj: Any) -> Any:
    """Plain JSON values: numpy scalars and arrays converted, non-finite floats as None."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    return obj


def cell_onsets(series: dict[str, np.ndarray], n_cells: int,
                fraction: float = 0.1) -> list[float | None]:
    """Per cell, the first injection time at which its deposit count reaches ``fraction`` of
    the cell's largest count (None: no deposits); a stray early capture does not count."""
    out: list[float | None] = []
    t = series["t"]
    for k in range(n_cells):
        d = series.get(f"deposits_cell_{k}")
        if d is None or not d.size or d.max() <= 0:
            out.append(None)
            continue
        hit = np.flatnonzero(d >= max(1.0, fraction * d.max()))
        out.append(float(t[hit[0]]))
    return out


def run_summary(cfg: SPHConfig, geom, solver: Solver, recorder: SeriesRecorder | SeriesMean,
                series: dict[str, np.ndarray]) -> dict[str, Any]:
    """The run's numbers: groups, drive, extremes of density and Mach, deposits per cell."""
    state = solver.state
    fluid = state.kind == KIND_FLUID
    U = solver.superficial_velocity()
    groups_est = dimensionless_groups(cfg)
    groups = dimensionless_groups(cfg, U if U != 0 else None)
    has = series["t"].size > 0
    after = series["t"] >= 0 if has else np.zeros(0, bool)
    max_derr = float(np.nanmax(series["max_density_error"])) if has else 0.0
    max_mach = float(np.nanmax(series["mach"])) if has else 0.0
    err = series["tracking_error"][after] if has else np.zeros(0)
    n_cells = recorder.n_cells
    onsets = cell_onsets(series, n_cells) if has else [None] * n_cells
    known = [t for t in onsets if t is not None]
    U_ref = recorder.U_ref
    return {
        "config": cfg.to_dict(),
        "geometry": geom.summary(),
        "dt": solver.dt,
        "dt_limits": cfg.time_step_limits(),
        "steps": state.step,
        "n_steps": solver.n_steps,
        "spinup_steps": solver.n_spinup_steps,
        "dimensionless_groups_estimated": groups_est,
        "dimensionless_groups": groups,
        "warnings": warnings_for(groups, max_derr, max_mach),
        "max_density_error": max_derr,
        "max_mach": max_mach,
        "drive": {
            "kind": solver.drive.kind,
            "U_target": solver.drive.target,
            "g_final": solver.drive.g,
            "max_abs_tracking_error": float(np.nanmax(np.abs(err))) if err.size and
            np.isfinite(err).any() else None,
        },
        "time_scale_s": recorder.cell_length / U_ref if U_ref else None,
        "U_ref": U_ref,
        "K_init": recorder.K_init,
        "K_final": float(series["K"][-1]) if has else None,
        "K_gebart": gebart_square(cfg.D, cfg.S) if cfg.geometry == "array" else None,
        "deposits": int((state.kind == KIND_DEPOSIT).sum()),
        "deposits_made": solver.deposits_made,
        "deposits_released": solver.deposits_released,
        "deposits_enclosed": solver.deposits_enclosed,
        "deposits_sealed": solver.deposits_sealed,
        "deposits_per_cell": [int(series[f"deposits_cell_{k}"][-1]) if has else 0
                              for k in range(n_cells)],
        "cell_onset_times": onsets,
        "cell_onset_delay": float(np.mean(np.diff(known))) if len(known) > 1 else None,
        "n_fluid": int(fluid.sum()),
        "neighbour_builds": solver.nlist.builds,
    }


def _as_config(config: SPHConfig | dict | str | Path) -> SPHConfig:
    if isinstance(config, (str, Path)):
        return config_from_file(config)
    if isinstance(config, dict):
        return SPHConfig.from_dict(config)
    config.validate()
    return config


def _nan_if_none(v: float | None) -> float:
    return v if v is not None else float("nan")


class _Run:
    """One run's solver and outputs: the steps the time loop of :func:`run` calls (sampling,
    snapshots, checkpoints, restore, the steady verdict), each a method of its own."""

    def __init__(self, cfg: SPHConfig, out: Path | None, offset: float | None = None) -> None:
        self.cfg = cfg
        self.out = out
        self.geom = build_geometry(cfg, offset)
        self.recorder = SeriesRecorder(
            cfg.mu, cfg.rho0, cfg.c, self.geom.Lx * self.geom.Ly,
            cell_length=cfg.S if cfg.geometry == "array" else self.geom.Lx,
            n_cells=cfg.nx if cfg.geometry == "array" else 1, U_target=cfg.target_velocity)
        self.snap_times = sorted(float(t) for t in cfg.snapshot_times)
        self.next_snap = 0
        self.checkpoints: list[Path] = []
        self.snapshots: list[Path] = []
        self.steady: SteadyCriterion | None = None     # set with the solver (arm_steady)
        self.verdict: SteadyVerdict | None = None
        self.solver: Solver

    @property
    def series(self) -> SeriesRecorder | SeriesMean:
        """The series the run reports (and steady mode judges)."""
        return self.recorder

    @property
    def n_particles(self) -> int:
        """Particles stepped per step (the speed figures' count)."""
        return self.geom.n_total

    def start(self) -> None:
        """A fresh run: the initial state, its sample and the snapshots due at t = 0."""
        self.set_up(State.initial(self.cfg, self.geom))
        self.sample()
        self.take_snapshots()

    def set_up(self, state: State) -> None:
        """The solver on ``state``, and steady mode's criterion with it."""
        self.solver = Solver(self.cfg, self.geom, state)
        self.arm_steady()

    def restore(self, checkpoint: Path) -> None:
        """Continue from ``checkpoint``: state, series so far, snapshot cursor, counters, drive."""
        state, extra, saved_cfg = load_checkpoint(checkpoint)
        bad = physics_mismatch(saved_cfg, self.cfg.to_dict())
        if bad:
            raise ValueError(f"checkpoint was made with different physics: {bad}")
        self.resume(state, extra)

    def resume(self, state: State, extra: dict[str, Any]) -> None:
        """Continue from a checkpointed ``state`` and its ``extra`` (see :meth:`checkpoint`)."""
        if state.x.size != self.geom.n_total:
            raise ValueError("checkpoint particle count does not match the geometry")
        k_init = float(extra["K_init"])
        u_init = float(extra.get("U_init", np.nan))
        self.recorder.load(extra["series"], None if math.isnan(k_init) else k_init,
                           None if math.isnan(u_init) else u_init)
        self.next_snap = int(extra["next_snapshot"])
        self.set_up(state)
        solver = self.solver
        (solver.deposits_made, solver.deposits_released, solver.deposits_enclosed,
         solver.deposits_sealed) = (*(int(v) for v in extra["counters"]), 0, 0, 0)[:4]
        if extra.get("drive") is not None:
            solver.drive.load(extra["drive"])

    def checkpoint(self) -> None:
        """Save the state and everything :meth:`restore` needs (once per step at most)."""
        step = self.solver.state.step
        if self.out is None or (self.checkpoints and
                                self.checkpoints[-1].stem == f"ckpt_{step:09d}"):
            return
        path = self.out / "checkpoints" / f"ckpt_{step:09d}.npz"
        save_checkpoint(path, self.solver.state, self.checkpoint_extra(), self.cfg.to_dict(),
                        partner=self.checkpoint_partner())
        self.checkpoints.append(path)

    def checkpoint_extra(self) -> dict[str, Any]:
        """What :meth:`resume` needs besides the state: series, K_init, cursor, counters, drive."""
        solver, recorder = self.solver, self.recorder
        return {
            "series": recorder.as_array(), "K_init": _nan_if_none(recorder.K_init),
            "U_init": _nan_if_none(recorder.U_init),
            "next_snapshot": self.next_snap,
            "counters": np.array([solver.deposits_made, solver.deposits_released,
                                  solver.deposits_enclosed, solver.deposits_sealed]),
            "drive": solver.drive.state_array()}

    def checkpoint_partner(self) -> tuple[State, dict[str, Any]] | None:
        """A paired run's second lattice for the checkpoint (None: a single lattice)."""
        return None

    def dimensionless(self, t: float) -> float:
        u_ref = self.recorder.U_ref
        return t * u_ref / self.recorder.cell_length if u_ref else float("nan")

    def take_snapshots(self, final: bool = False) -> None:
        """Snapshots due by now; ``final``: the run stopped early, so one more of the last
        state stands for those it will not reach."""
        solver = self.solver
        due = self.snap_times
        while self.next_snap < len(due) and (
                final or solver.injection_time >= due[self.next_snap] - 1e-12 * max(1.0, solver.dt)):
            if self.out is not None:
                p = self.out / "snapshots" / f"snap_{self.next_snap:04d}.npz"
                write_snapshot(p, solver.injection_time, solver.state, self.cfg.C_in,
                               self.geom.Lx, self.geom.Ly,
                               t_dimensionless=self.dimensionless(solver.injection_time))
                self.snapshots.append(p)
            self.next_snap = len(due) if final else self.next_snap + 1

    def record_k_init(self) -> None:
        """K_init from the first state after the spin-up."""
        if self.recorder.K_init is None and self.solver.state.step >= self.solver.n_spinup_steps:
            self.recorder.set_k_init(self.solver.state, self.solver.drive.g)

    def sample(self) -> None:
        self.record_k_init()
        solver = self.solver
        u = solver.superficial_velocity()
        self.recorder.sample(solver.injection_time, solver.state, solver.drive.g,
                             solver.drive.tracking_error(u))

    def arm_steady(self) -> None:
        """Steady mode's criterion, with the drive's settling time for its drift test
        (steady.py); None outside steady mode."""
        cfg = self.cfg
        self.steady = SteadyCriterion(cfg.steady_tolerance, cfg.steady_window,
                                      cfg.steady_min_time, with_deposits=cfg.deposition,
                                      relaxation_time=self.solver.drive.settling_time) \
            if cfg.stop_when_steady else None

    def levelled(self) -> bool:
        """Steady mode's verdict on the series so far (always False outside steady mode)."""
        if self.steady is None or not self.solver.injection_time > 0:
            return False
        self.verdict = self.judge(self.steady)
        return self.verdict.levelled

    def judge(self, steady: SteadyCriterion) -> SteadyVerdict:
        """``steady``'s verdict on the series so far (converting only its window)."""
        columns = self.recorder.columns
        return steady.judge_rows(self.recorder.rows, columns.index("t"), columns.index("K"),
                                 columns.index("deposits"))

    def step_once(self) -> None:
        """One step (K_init first, when the spin-up has just ended)."""
        self.record_k_init()
        self.solver.step()

    def advance(self, chunk_end: int) -> bool:
        """Step to ``chunk_end`` with the outputs due on the way; True when steady mode stops."""
        cfg, solver = self.cfg, self.solver
        state = solver.state
        while state.step < chunk_end:
            self.step_once()
            stopped = False
            if state.step % cfg.series_every == 0 or state.step == solver.n_steps:
                self.sample()
                stopped = self.levelled()
            self.take_snapshots(final=stopped)
            if cfg.checkpoint_every and state.step % cfg.checkpoint_every == 0:
                self.checkpoint()
            if stopped:
                return True
        return False

    def check_finite(self) -> None:
        """Raise :class:`RunUnstable` (with the last finite sample) once the state has NaNs."""
        state, solver = self.solver.state, self.solver
        if np.isfinite(state.vx).all() and np.isfinite(state.rho).all():
            return
        finite = [r for r in self.recorder.rows if math.isfinite(r[1])]
        last = finite[-1] if finite else None
        detail = (f"; last finite sample: t U/S = {last[10]:.3g}, K/K_init = {last[2]:.3g}, "
                  f"max density variation {last[5]:.3g}, Mach {last[6]:.3g}, "
                  f"deposits {last[3]:.0f}") if last else ""
        raise RunUnstable(
            f"the run went unstable (non-finite velocities or densities) by step "
            f"{state.step} of {solver.n_steps}{detail}: raise the sound speed c (or "
            "lower V_cr/U, which narrows the throats less)")

    def result(self, status: str, stopped_steady: bool, wall: float, steps_done: int) -> RunResult:
        """Summary (with the steady verdict and the speed), written with the series."""
        cfg, solver, recorder = self.cfg, self.solver, self.series
        series_arr = recorder.as_array()
        series = recorder.as_dict()
        summary = run_summary(cfg, self.geom, solver, recorder, series)
        verdict = self.verdict
        n = self.n_particles
        summary.update({
            "status": status,
            "steady": None if self.steady is None else {
                "reached": stopped_steady, "tolerance": cfg.steady_tolerance,
                "window": cfg.steady_window,
                "t_stop": solver.injection_time if stopped_steady else None,
                "K_spread": verdict.K_spread if verdict else None,
                "K_drift": verdict.K_drift if verdict else None,
                "relaxation_time": self.steady.relaxation_time,
                "deposit_spread": verdict.deposit_spread if verdict else None,
                "window_samples": verdict.samples if verdict else 0},
            "wall_time_s": wall,
            "particle_steps_per_second": steps_done * n / wall if wall > 0 else None,
        })
        summary.update(self.pair_summary())
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            write_series(self.out, series_arr, recorder.columns)
            (self.out / "summary.json").write_text(json.dumps(json_safe(summary), indent=2))
        return RunResult(status=status, series=series, summary=summary, state=solver.state,
                         out_dir=self.out, checkpoints=self.checkpoints,
                         snapshots=self.snapshots)

    def pair_summary(self) -> dict[str, Any]:
        """A paired run's own summary entries (none for a single lattice)."""
        return {}


class _PairRun(_Run):
    """A paired run (``lattice_pair``): this run's lattice, offset :data:`PAIR_OFFSETS` [0],
    writes the snapshots and checkpoints; its partner, offset [1], steps with it, sample for
    sample; the series, steady mode and summary use their mean (:class:`SeriesMean`)."""

    def __init__(self, cfg: SPHConfig, out: Path | None) -> None:
        super().__init__(cfg, out, PAIR_OFFSETS[0])
        self.partner = _Run(cfg, None, PAIR_OFFSETS[1])
        self.mean = SeriesMean(self.recorder, self.partner.recorder)

    @property
    def series(self) -> SeriesMean:
        return self.mean

    @property
    def n_particles(self) -> int:
        return self.geom.n_total + self.partner.geom.n_total

    def start(self) -> None:
        self.partner.set_up(State.initial(self.cfg, self.partner.geom))
        super().start()

    def restore(self, checkpoint: Path) -> None:
        super().restore(checkpoint)
        state, extra, _ = load_checkpoint(checkpoint, PARTNER_PREFIX)
        self.partner.resume(state, extra)

    def checkpoint_partner(self) -> tuple[State, dict[str, Any]]:
        return self.partner.solver.state, self.partner.checkpoint_extra()

    def judge(self, steady: SteadyCriterion) -> SteadyVerdict:
        series = self.mean.as_dict()        # extended sample by sample, not rebuilt
        return steady.judge(series["t"], series["K"], series["deposits"])

    def step_once(self) -> None:
        self.partner.step_once()
        super().step_once()

    def sample(self) -> None:
        self.partner.sample()
        super().sample()

    def check_finite(self) -> None:
        self.partner.check_finite()
        super().check_finite()

    def pair_summary(self) -> dict[str, Any]:
        members = (self, self.partner)
        k = self.recorder.columns.index("K")
        a, b = (float(m.recorder.rows[-1][k]) for m in members)   # sampled from the start
        half = 0.5 * abs(a - b)
        return {"lattice_pair": {
            "offsets": list(PAIR_OFFSETS),
            "K_final": [a, b],
            "K_init": [m.recorder.K_init for m in members],
            "K_half_difference": half,
            "K_relative_half_difference": half / abs(0.5 * (a + b)) if a + b != 0 else None,
            "geometry": [m.geom.summary() for m in members]}}


def run(config: SPHConfig | dict | str | Path, out_dir: str | Path | None = None, *,
        restart_from: str | Path | None = None,
        progress: ProgressCallback | None = None,
        should_cancel: CancelCheck | None = None,
        on_chunk: ChunkHook | None = None) -> RunResult:
    """Run (or continue) a simulation; write outputs under ``out_dir`` when it is given.

    ``on_chunk(recorder)`` lets a caller read the series so far and ask for a checkpoint by
    wall-clock time (the service checkpoints every few minutes, not every N steps).

    ``config``: an :class:`SPHConfig`, a dict of its fields, or a TOML/JSON file path (solver
    fields under ``[sph]``, or dimensionless groups under ``[similarity]``).
    Files: ``summary.json``, ``series.csv``/``series.npz``, ``snapshots/snap_NNNN.npz`` and
    ``checkpoints/ckpt_SSSSSSSSS.npz`` (formats in :mod:`snapshots` and :mod:`checkpoint`).
    """
    cfg = _as_config(config)
    # numba.config sets NUMBA_NUM_THREADS from the environment at run time (_EnvReloader): no stub
    max_threads = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
    numba.set_num_threads(max(1, min(cfg.threads, max_threads)))
    job = (_PairRun if cfg.lattice_pair else _Run)(cfg, Path(out_dir) if out_dir is not None
                                                    else None)
    if restart_from is None:
        job.start()
    else:
        job.restore(Path(restart_from))
    solver, state = job.solver, job.solver.state
    status = "finished"
    stopped_steady = False
    t_wall = time.perf_counter()
    steps_done = 0
    while state.step < solver.n_steps:
        t_chunk = time.perf_counter()
        step_before = state.step
        stopped_steady = job.advance(min(state.step + cfg.chunk_steps, solver.n_steps))
        steps_chunk = state.step - step_before
        steps_done += steps_chunk
        job.check_finite()
        elapsed = time.perf_counter() - t_chunk
        rate = steps_chunk * job.n_particles / elapsed if elapsed > 0 else float("inf")
        if progress is not None:
            progress(1.0 if stopped_steady else state.step / solver.n_steps,
                     solver.injection_time, rate)
        if stopped_steady:
            break
        if on_chunk is not None and on_chunk(job.series) and state.step < solver.n_steps:
            job.checkpoint()
        if should_cancel is not None and state.step < solver.n_steps and should_cancel():
            status = "cancelled"
            if not (cfg.checkpoint_every and state.step % cfg.checkpoint_every == 0):
                job.checkpoint()
            break
    return job.result(status, stopped_steady, time.perf_counter() - t_wall, steps_done)
