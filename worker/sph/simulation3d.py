"""The 3-D run: time loop in chunks, series, snapshots, checkpoints, progress and
cancellation (no numerics here; the step is :class:`~worker.sph.solver3d.Solver3D`).

A 3-D run's parameters, as the service stores them and the CLI's ``[sph3d]`` file gives
them, are the fields of :class:`~worker.sph.solver3d.Config3D` plus ``snapshot_times``
(injection times of particle snapshots) and ``dimension = 3`` (what tells them from a 2-D
run's). :func:`resolve_parameters_3d` fills what was left to the sizing rule of
:mod:`worker.sph.run3d` (``g``, ``t_end``), so that the stored parameters say everything the
run does. ``run_3d(parameters, out_dir)`` advances the solver in chunks of ``chunk_steps``
steps and calls ``progress(fraction, t, particle_steps_per_s)``, ``on_chunk(recorder)`` (True:
checkpoint now) and ``should_cancel()`` between them, as :func:`worker.sph.simulation.run`
does; a cancelled run checkpoints and ``run_3d(..., restart_from=checkpoint)`` continues it
bit for bit.

Outputs under ``out_dir``: ``summary.json``, ``series.csv`` / ``series.npz`` (columns
:data:`SERIES_COLUMNS_3D`), ``snapshots/snap_NNNN.npz`` (:func:`snapshots.write_snapshot_3d`)
and ``checkpoints/ckpt_SSSSSSSSS.npz``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np

from worker.sph.checkpoint import (
    RUN_CONTROL_FIELDS,
    physics_mismatch,
    read_checkpoint,
    write_checkpoint,
)
from worker.sph.geometry3d import Geometry3D
from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID
from worker.sph.parameters import DEFAULT_SNAPSHOTS
from worker.sph.run3d import estimated_permeability, size_run
from worker.sph.simulation import RunResult, RunUnstable, json_safe
from worker.sph.snapshots import write_series, write_snapshot_3d
from worker.sph.solver3d import Config3D, Solver3D, State3D, build_geometry, zick_homsy_drag
from worker.sph.sphere_array_drag import SPHERES_PER_CUBE, drag_coefficient
from worker.sph.steady import SteadyCriterion

DIMENSION_KEY = "dimension"
#: Columns of a 3-D run's series: injection time (s), K (m2), K / K_init (NaN before
#: injection or without deposition), deposits, max speed (m/s), max |rho/rho0 - 1|, Mach,
#: fluid mass (kg), the applied body force (m/s2), the superficial velocity (m/s) and the
#: fluid's mean C / C_in.
SERIES_COLUMNS_3D = ("t", "K", "K_ratio", "deposits", "max_speed", "max_density_error",
                     "mach", "fluid_mass", "g", "U", "mean_C")
#: Run-control fields a continuation may change (the 2-D set and the 3-D sample cadence).
RUN_CONTROL_FIELDS_3D = RUN_CONTROL_FIELDS | {"sample_every"}
#: Density variation and Mach number above which the summary warns (the 2-D thresholds).
DENSITY_WARNING = 0.03
MACH_WARNING = 0.1

ProgressCallback = Callable[[float, float, float], None]
CancelCheck = Callable[[], bool]


def is_3d(parameters: dict[str, Any]) -> bool:
    """Whether stored parameters describe a 3-D run."""
    return parameters.get(DIMENSION_KEY) == 3


def config_fields_3d(parameters: dict[str, Any]) -> dict[str, Any]:
    """The Config3D fields of a 3-D run's parameters; unknown keys are an error naming them."""
    data = {k: v for k, v in parameters.items() if k not in (DIMENSION_KEY, "snapshot_times")}
    names = {f.name for f in dataclasses.fields(Config3D)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"unknown 3-D configuration keys: {unknown}")
    return data


#: The wall extrapolation cap of a random pack left unset: 3 (Config3D's, the cubic arrays')
#: ran a consolidated pack (porosity 0.27) to divergence at step ~1,300; 1.5 held its density
#: error at 0.2 % to steady state (docs/sph3d.md, "The tube's K0 from SPH").
RANDOM_PACK_WALL_CAP = 1.5


def resolve_parameters_3d(parameters: dict[str, Any],
                          build: Callable[[Config3D], Geometry3D] = build_geometry
                          ) -> dict[str, Any]:
    """Explicit parameters: ``g`` and ``t_end`` left unset (None) sized by
    :func:`worker.sph.run3d.size_run`, an unset ``wall_extrapolation_cap`` 1.5 for a random
    pack (:data:`RANDOM_PACK_WALL_CAP`) and Config3D's 3 otherwise, snapshot times spread
    over ``[0, t_end]`` when none are given, ``dimension = 3``. Raises ``ValueError`` naming
    a field that is wrong. ``build`` lays the particles the sizing needs (a caller that
    needs them again may pass one that keeps them)."""
    data = config_fields_3d(parameters)
    given = {k for k, v in data.items() if v is not None}
    unset = {k for k in ("g", "t_end", "wall_extrapolation_cap") if data.get(k) is None}
    cfg = Config3D(**{k: v for k, v in data.items() if k not in unset})
    if "wall_extrapolation_cap" in unset and cfg.geometry == "random":
        cfg.wall_extrapolation_cap = RANDOM_PACK_WALL_CAP
    cfg.validate()
    if unset & {"g", "t_end"}:
        size_run(cfg, given, build(cfg))
    out = {DIMENSION_KEY: 3, **cfg.to_dict()}
    times = parameters.get("snapshot_times")
    if not times:
        times = [cfg.t_end * k / (DEFAULT_SNAPSHOTS - 1) for k in range(DEFAULT_SNAPSHOTS)]
    out["snapshot_times"] = sorted({float(t) for t in times})
    return out


def config_3d(parameters: dict[str, Any]) -> Config3D:
    """The validated Config3D of resolved parameters."""
    cfg = Config3D(**config_fields_3d(parameters))
    cfg.validate()
    return cfg


class Recorder3D:
    """The series so far: one row of :data:`SERIES_COLUMNS_3D` per sample, and ``K_init``."""

    columns = SERIES_COLUMNS_3D

    def __init__(self) -> None:
        self.rows: list[tuple[float, ...]] = []
        self.K_init: float | None = None
        self.U_init: float | None = None

    def sample(self, solver: Solver3D, g_applied: float, with_ratio: bool) -> dict[str, float]:
        row = solver.sample(g_applied)
        if with_ratio and self.K_init is None and row["t"] >= 0 and row["K"] != 0:
            self.K_init, self.U_init = row["K"], row["U"]
        ratio = row["K"] / self.K_init if self.K_init else float("nan")
        self.rows.append((row["t"], row["K"], ratio, row["deposits"], row["max_speed"],
                          row["max_density_error"], row["mach"], row["fluid_mass"], g_applied,
                          row["U"], row["mean_C"]))
        return row

    def as_array(self) -> np.ndarray:
        return np.asarray(self.rows, dtype=float).reshape(-1, len(self.columns))

    def as_dict(self) -> dict[str, np.ndarray]:
        arr = self.as_array()
        return {c: arr[:, k] for k, c in enumerate(self.columns)}

    def load(self, arr: np.ndarray, K_init: float, U_init: float) -> None:
        self.rows = [tuple(float(v) for v in r) for r in np.asarray(arr).reshape(-1, len(self.columns))]
        self.K_init = None if math.isnan(K_init) else K_init
        self.U_init = None if math.isnan(U_init) else U_init


COUNTERS = ("deposits_enclosed", "deposits_made", "deposits_released", "deposits_sealed")


def _counters(solver: Solver3D) -> dict[str, int]:
    """The solver's deposit counters."""
    return {name: int(getattr(solver, name)) for name in COUNTERS}


#: The State3D arrays a checkpoint holds (all but the step).
STATE_ARRAYS_3D = tuple(f.name for f in dataclasses.fields(State3D) if f.name != "step")


def save_checkpoint_3d(path: Path, state: State3D, extra: dict[str, Any],
                       config: dict[str, Any]) -> None:
    """Every State3D array, the step, ``extra`` and the configuration (checkpoint.py's file)."""
    write_checkpoint(path, {k: getattr(state, k) for k in STATE_ARRAYS_3D}, state.step, extra,
                     config)


def load_checkpoint_3d(path: Path) -> tuple[dict[str, np.ndarray], int, dict[str, Any], dict]:
    """The state arrays, the step, the extras and the configuration of a 3-D checkpoint."""
    arrays, step, extra, config = read_checkpoint(path, STATE_ARRAYS_3D)
    missing = [n for n in STATE_ARRAYS_3D if n not in arrays]
    if missing:
        raise ValueError(f"{path.name}: not a 3-D checkpoint of this version (lacks {missing})")
    return arrays, step, extra, config


class _Run3D:
    """One 3-D run's solver and outputs: the steps :func:`run_3d`'s loop calls."""

    def __init__(self, parameters: dict[str, Any], out: Path | None) -> None:
        self.parameters = parameters
        self.cfg = config_3d(parameters)
        self.out = out
        self.geom = build_geometry(self.cfg)
        self.solver = Solver3D(self.cfg, self.geom)
        self.recorder = Recorder3D()
        self.snap_times = sorted(float(t) for t in parameters.get("snapshot_times") or [])
        self.next_snap = 0
        self.checkpoints: list[Path] = []
        self.snapshots: list[Path] = []
        cfg = self.cfg
        self.steady = SteadyCriterion(cfg.steady_tolerance, cfg.steady_window,
                                      cfg.steady_min_time, with_deposits=cfg.deposition,
                                      relaxation_time=self.solver.drive.settling_time) \
            if cfg.stop_when_steady else None
        self.steady_reached = False
        self.n_steps = self.solver.spinup_steps + math.ceil(cfg.t_end / self.solver.dt - 1e-9)

    def config_dict(self) -> dict[str, Any]:
        return {DIMENSION_KEY: 3, **self.cfg.to_dict()}

    def start(self) -> None:
        self.sample()
        self.take_snapshots()

    def restore(self, checkpoint: Path) -> None:
        arrays, step, extra, saved = load_checkpoint_3d(checkpoint)
        bad = [k for k in physics_mismatch(saved, self.config_dict())
               if k not in RUN_CONTROL_FIELDS_3D]
        if bad:
            raise ValueError(f"checkpoint was made with different physics: {bad}")
        state = self.solver.state
        if arrays["x"].size != state.x.size:
            raise ValueError("checkpoint particle count does not match the geometry")
        for name, arr in arrays.items():
            getattr(state, name)[:] = arr
        state.step = step
        self.solver.kinds_changed()
        self.solver.nlist.build(state.x, state.y, state.z)
        self.solver.drive.load(extra["drive"])
        self.recorder.load(extra["series"], float(extra["K_init"]), float(extra["U_init"]))
        self.next_snap = int(extra["next_snapshot"])
        for name, value in zip(COUNTERS, extra["counters"]):
            setattr(self.solver, name, int(value))

    def checkpoint(self) -> None:
        step = self.solver.state.step
        if self.out is None or (self.checkpoints and
                                self.checkpoints[-1].stem == f"ckpt_{step:09d}"):
            return
        rec = self.recorder
        counters = _counters(self.solver)
        path = self.out / "checkpoints" / f"ckpt_{step:09d}.npz"
        save_checkpoint_3d(path, self.solver.state, {
            "series": rec.as_array(), "K_init": rec.K_init if rec.K_init else math.nan,
            "U_init": rec.U_init if rec.U_init else math.nan, "next_snapshot": self.next_snap,
            "counters": np.array([counters[k] for k in COUNTERS]),
            "drive": self.solver.drive.state_array()}, self.config_dict())
        self.checkpoints.append(path)

    def sample(self) -> dict[str, float]:
        return self.recorder.sample(self.solver, self.solver.drive.g, self.cfg.deposition)

    def take_snapshots(self, final: bool = False) -> None:
        t = self.solver.injection_time
        due = self.snap_times
        while self.next_snap < len(due) and (
                final or t >= due[self.next_snap] - 1e-12 * max(1.0, self.solver.dt)):
            if self.out is not None:
                p = self.out / "snapshots" / f"snap_{self.next_snap:04d}.npz"
                write_snapshot_3d(p, t, self.solver.state, self.geom, C_in=self.cfg.C_in)
                self.snapshots.append(p)
            self.next_snap = len(due) if final else self.next_snap + 1

    def levelled(self) -> bool:
        if self.steady is None or not self.solver.injection_time > 0:
            return False
        arr = self.recorder.as_array()
        after = arr[:, 0] >= 0
        return self.steady.judge(arr[after, 0], arr[after, 1], arr[after, 3]).levelled

    def advance(self, chunk_end: int) -> bool:
        """Step to ``chunk_end`` with the outputs due on the way; True when steady mode stops."""
        solver, cfg = self.solver, self.cfg
        state = solver.state
        while state.step < chunk_end:
            g_applied = solver.drive.g
            solver.step()
            stopped = False
            if state.step % cfg.sample_every == 0 or state.step == self.n_steps:
                row = self.recorder.sample(solver, g_applied, cfg.deposition)
                if not math.isfinite(row["K"]):
                    raise RunUnstable(
                        f"the 3-D run went unstable (non-finite velocities) by step "
                        f"{state.step} of {self.n_steps}: lower g (or U), or raise c")
                stopped = self.levelled()
            self.take_snapshots(final=stopped)
            if stopped:
                self.steady_reached = True
                return True
        return False

    def summary(self, status: str, wall: float, steps_done: int) -> dict[str, Any]:
        cfg, solver, geom, rec = self.cfg, self.solver, self.geom, self.recorder
        series = rec.as_dict()
        has = series["t"].size > 0
        max_derr = float(np.nanmax(series["max_density_error"])) if has else 0.0
        max_mach = float(np.nanmax(series["mach"])) if has else 0.0
        warnings = []
        if max_derr > DENSITY_WARNING:
            warnings.append(f"max density variation {max_derr:.3g} > {DENSITY_WARNING}: the "
                            "flow is not nearly incompressible; lower g (or U) or raise c")
        if max_mach > MACH_WARNING:
            warnings.append(f"max Mach number {max_mach:.3g} > {MACH_WARNING}: raise c")
        U_ref = solver.drive.target if solver.drive.kind == "rate" else rec.U_init
        state = solver.state
        n = geom.n_total
        out: dict[str, Any] = {
            "dimension": 3, "status": status, "config": cfg.to_dict(),
            "geometry": {"kind": geom.kind_name, "n_particles": n, "n_fluid": geom.n_fluid,
                         "n_wall": geom.n_wall, "dx": geom.dx, "h": geom.h,
                         "Lx": geom.Lx, "Ly": geom.Ly, "Lz": geom.Lz,
                         "porosity_discrete": geom.porosity_discrete},
            "dt": solver.dt, "c": solver.c, "steps": state.step, "n_steps": self.n_steps,
            "warnings": warnings, "max_density_error": max_derr, "max_mach": max_mach,
            "drive": {"kind": solver.drive.kind, "U_target": solver.drive.target,
                      "g_final": solver.drive.g},
            "K_init": rec.K_init, "K_final": float(series["K"][-1]) if has else None,
            "U_ref": U_ref, "time_scale_s": geom.Lx / U_ref if U_ref else None,
            "deposits": int((state.kind == KIND_DEPOSIT).sum()),
            **_counters(solver),
            "n_fluid": int((state.kind == KIND_FLUID).sum()),
            "steady": None if self.steady is None else {
                "reached": self.steady_reached, "tolerance": cfg.steady_tolerance,
                "window": cfg.steady_window,
                "t_stop": solver.injection_time if self.steady_reached else None},
            "wall_time_s": wall,
            "particle_steps_per_second": steps_done * n / wall if wall > 0 else None,
            "bhat_fallbacks": int(np.count_nonzero((solver.status != 0)
                                                   & (state.kind == KIND_FLUID))),
        }
        if geom.pack is not None:
            out["porosity"] = 1.0 - geom.pack.solid_volume_fraction()
            out["K_estimate"] = estimated_permeability(cfg, geom)
            if cfg.geometry in SPHERES_PER_CUBE and has:
                a = float(geom.pack.radii[0])
                out["zick_homsy_drag"] = zick_homsy_drag(float(series["K"][-1]), geom.pack.L,
                                                         a) / SPHERES_PER_CUBE[cfg.geometry]
                out["drag_reference"] = drag_coefficient(cfg.geometry, cfg.solid_fraction)
        return out

    def result(self, status: str, wall: float, steps_done: int) -> RunResult:
        summary = self.summary(status, wall, steps_done)
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            write_series(self.out, self.recorder.as_array(), self.recorder.columns)
            (self.out / "summary.json").write_text(json.dumps(json_safe(summary), indent=2))
        return RunResult(status=status, series=self.recorder.as_dict(), summary=summary,
                         state=self.solver.state, out_dir=self.out,
                         checkpoints=self.checkpoints, snapshots=self.snapshots)


def run_3d(parameters: dict[str, Any], out_dir: str | Path | None = None, *,
           restart_from: str | Path | None = None, threads: int = 1, chunk_steps: int = 50,
           progress: ProgressCallback | None = None, should_cancel: CancelCheck | None = None,
           on_chunk: Callable[[Recorder3D], bool] | None = None) -> RunResult:
    """Run (or continue) a 3-D run from its resolved parameters (module docstring)."""
    max_threads = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
    numba.set_num_threads(max(1, min(threads, max_threads)))
    job = _Run3D(parameters, Path(out_dir) if out_dir is not None else None)
    if restart_from is None:
        job.start()
    else:
        job.restore(Path(restart_from))
    state = job.solver.state
    status = "finished"
    t_wall = time.perf_counter()
    steps_done = 0
    while state.step < job.n_steps:
        t_chunk = time.perf_counter()
        before = state.step
        stopped = job.advance(min(state.step + chunk_steps, job.n_steps))
        steps_done += state.step - before
        elapsed = time.perf_counter() - t_chunk
        rate = (state.step - before) * job.geom.n_total / elapsed if elapsed > 0 else math.inf
        if progress is not None:
            progress(1.0 if stopped else state.step / job.n_steps, job.solver.injection_time,
                     rate)
        if stopped:
            break
        if on_chunk is not None and on_chunk(job.recorder) and state.step < job.n_steps:
            job.checkpoint()
        if should_cancel is not None and state.step < job.n_steps and should_cancel():
            status = "cancelled"
            job.checkpoint()
            break
    return job.result(status, time.perf_counter() - t_wall, steps_done)
