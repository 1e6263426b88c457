"""Pore-scale runs and sweeps: cost estimates, limits, submission, identity, reads.

A run is a :class:`~backend.db.tables.Simulation` row tied to one ``simulation`` job. Its
parameters are stored canonical (defaults filled in), and their SHA-256 finds an identical
earlier run, which is returned instead of a new one unless the caller asks for a new run.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import secrets
import statistics
from dataclasses import dataclass
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend import queue
from backend.crud import jobs as jobs_crud
from backend.crud import quotas
from backend.db.tables import Job, JobStatus, Simulation, SimulationSnapshot, Sweep
from backend.geometry_3d import geometry_3d
from backend.settings import Settings
from worker.sph import geometry as geometry2d
from worker.sph import solver3d
from worker.sph.config import SPHConfig, dimensionless_groups, warnings_for
from worker.sph.run3d import estimated_permeability as estimated_permeability_3d
from worker.sph.simulation3d import config_3d, is_3d

TASK_NAME = queue.TASK_SIMULATION
#: Runs whose measured speed sets the estimate (the most recent finished ones).
THROUGHPUT_SAMPLE = 20
#: Wall time allowed beyond the solver's own for compilation, start-up and storing results.
START_ALLOWANCE_S = 120.0


class ParameterLimitError(ValueError):
    """Valid parameters whose run is larger than this installation accepts."""

    def __init__(self, field: str, message: str, expected: str) -> None:
        super().__init__(message)
        self.field, self.expected = field, expected

    def detail(self, prefix: tuple[str, ...] = ("body", "parameters")) -> dict[str, Any]:
        path = (*prefix[1:], self.field) if self.field else prefix[1:]
        return {"message": str(self), "field": ".".join(path), "expected": self.expected}


@dataclass(frozen=True)
class Cost:
    n_particles: int
    n_fluid: int
    n_steps: int
    dt: float
    throughput: float
    throughput_source: str

    @property
    def particle_steps(self) -> float:
        return float(self.n_particles) * self.n_steps

    @property
    def expected_s(self) -> float:
        return self.particle_steps / self.throughput

    def time_limits(self, settings: Settings) -> dict[str, float]:
        soft = max(settings.sph_time_limit_min_s,
                   settings.sph_time_limit_factor * self.expected_s + START_ALLOWANCE_S)
        return {"soft_time_limit": round(soft), "time_limit": round(soft + 60)}


def canonical_sha256(parameters: dict[str, Any]) -> str:
    text = json.dumps(parameters, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def measured_throughput(session: Session, dimension: int = 2) -> float | None:
    """Median particle-steps/s of the most recent finished runs of this dimension on this
    installation (2-D and 3-D steps cost differently)."""
    rows = session.execute(
        select(Simulation.particle_steps_per_s, Simulation.parameters)
        .join(Job, Job.id == Simulation.job_id)
        .where(Job.status == JobStatus.succeeded.value, Simulation.particle_steps_per_s > 0)
        .order_by(Simulation.id.desc()).limit(4 * THROUGHPUT_SAMPLE)).all()
    rates = [rate for rate, parameters in rows
             if (3 if is_3d(parameters) else 2) == dimension][:THROUGHPUT_SAMPLE]
    return statistics.median(rates) if rates else None


def estimate(session: Session, settings: Settings, parameters: dict[str, Any]) -> Cost:
    """Particles, steps and expected wall time; :class:`ParameterLimitError` past the limits,
    or when the values are so extreme that the cost or the groups cannot be computed."""
    try:
        cost = _estimate(session, settings, parameters)
        estimate_report(cost, parameters)  # the groups must be computable too
    except (ArithmeticError, ValueError) as exc:
        if isinstance(exc, ParameterLimitError):
            raise
        raise ParameterLimitError(
            "", f"these parameters cannot be costed: {exc or type(exc).__name__} (values "
            "too extreme for floating point)", "values whose time step, particle count and "
            "dimensionless groups are finite and non-zero") from None
    return cost


def _estimate(session: Session, settings: Settings, parameters: dict[str, Any]) -> Cost:
    if is_3d(parameters):
        return _estimate_3d(session, settings, parameters)
    cfg = config_from(parameters)
    if parameters["t_end"] > settings.sph_max_t_end_s:
        raise ParameterLimitError("t_end", f"t_end = {parameters['t_end']} s is longer than "
                                  f"this installation accepts", f"<= {settings.sph_max_t_end_s}")
    dx = cfg.dx_effective
    offsets = geometry2d.lattice_offsets(cfg)   # a paired run steps two lattices
    if cfg.geometry == "array":
        lattice = (cfg.nx * cfg.S / dx) * (cfg.ny * cfg.S / dx) * len(offsets)
    else:
        lattice = (cfg.channel_length / dx) * (cfg.channel_width / dx + 3 * cfg.h_factor)
    if lattice > 2 * settings.sph_max_particles:  # refuse before laying out a huge lattice
        raise _too_many(math.ceil(lattice), settings)
    try:
        geometries = [geometry2d.build_geometry(cfg, offset) for offset in offsets]
    except ValueError as exc:   # e.g. a domain smaller than three kernel supports
        raise ParameterLimitError("dx", str(exc), "a domain of at least three kernel supports "
                                  "(h = h_factor dx) across: a finer dx or more cells") from None
    n_total = sum(g.n_total for g in geometries)
    n_fluid = sum(g.n_fluid for g in geometries)
    if n_total > settings.sph_max_particles:
        raise _too_many(n_total, settings)
    dt = cfg.time_step()
    if not dt > 1e-300:  # Cr or dt so small that the step underflows
        raise ParameterLimitError("dt" if cfg.dt is not None else "Cr",
                                  f"the time step {dt:.3g} s is too small to run",
                                  "a time step of at least 1e-300 s")
    steps = (cfg.spinup_time + cfg.t_end) / dt  # a tiny dt may overflow to inf
    if not math.isfinite(steps) or steps * n_total > settings.sph_max_particle_steps:
        raise ParameterLimitError(
            "dt" if cfg.dt is not None else "t_end",
            f"the run needs about {steps:.3g} steps of {dt:.3g} s for {n_total} "
            "particles, more than this installation accepts",
            f"<= {settings.sph_max_particle_steps:.3g} particle-steps: a larger dt, a shorter "
            "t_end or a coarser dx")
    _spinup, n_steps = cfg.step_counts(dt)
    measured = measured_throughput(session)
    cost = Cost(n_particles=n_total, n_fluid=n_fluid, n_steps=n_steps, dt=dt,
                throughput=measured or settings.sph_throughput * cfg.threads,
                throughput_source="median of recent runs" if measured else "configured")
    if cost.particle_steps > settings.sph_max_particle_steps:
        raise ParameterLimitError(
            "t_end", f"the run needs {cost.particle_steps:.3g} particle-steps "
            f"({cost.n_particles} particles x {n_steps} steps), more than this installation "
            f"accepts", f"<= {settings.sph_max_particle_steps:.3g} particle-steps: shorten "
            "t_end or coarsen dx")
    return cost


def _estimate_3d(session: Session, settings: Settings, parameters: dict[str, Any]) -> Cost:
    """The cost of a 3-D run (resolved parameters): its particles, steps and wall time."""
    cfg = config_3d(parameters)
    if cfg.t_end > settings.sph_max_t_end_s:
        raise ParameterLimitError("t_end", f"t_end = {cfg.t_end} s is longer than this "
                                  "installation accepts", f"<= {settings.sph_max_t_end_s}")
    if cfg.geometry == "channel":
        side = cfg.channel_gap
    elif cfg.geometry == "random":   # the largest cube the beads could need
        side = (cfg.n_beads * 4 / 3 * math.pi * cfg.r_max ** 3 / (1 - cfg.porosity)) ** (1 / 3)
    else:
        side = cfg.L
    dx = solver3d.requested_spacing(cfg, side)
    if (side / dx) ** 3 > 2 * settings.sph_max_particles:   # before laying out the lattice
        raise _too_many(math.ceil((side / dx) ** 3), settings, "spacings")
    try:
        geometry = geometry_3d(cfg)
    except ValueError as exc:
        raise ParameterLimitError("spacings", str(exc), "a cube of at least three kernel "
                                  "supports across: more spacings (or a finer dx)") from None
    if geometry.n_total > settings.sph_max_particles:
        raise _too_many(geometry.n_total, settings, "spacings")
    c = cfg.c if cfg.c is not None else solver3d.matched_sound_speed(cfg, geometry)
    dt = min(solver3d.time_step_limits(cfg, geometry.dx, geometry.h, c).values())
    # as Solver3D counts them: the spin-up's steps, then the injection's
    n_steps = math.ceil(cfg.spinup_time / dt - 1e-9) + math.ceil(cfg.t_end / dt - 1e-9)
    if n_steps * geometry.n_total > settings.sph_max_particle_steps:
        raise ParameterLimitError(
            "t_end", f"the run needs {n_steps * geometry.n_total:.3g} particle-steps "
            f"({geometry.n_total} particles x {n_steps} steps), more than this installation "
            f"accepts", f"<= {settings.sph_max_particle_steps:.3g} particle-steps: shorten "
            "t_end or use fewer spacings")
    measured = measured_throughput(session, dimension=3)
    return Cost(n_particles=geometry.n_total, n_fluid=geometry.n_fluid, n_steps=n_steps, dt=dt,
                throughput=measured or settings.sph3d_throughput * settings.sph_threads,
                throughput_source="median of recent 3-D runs" if measured else "configured")


def groups_3d(parameters: dict[str, Any]) -> dict[str, float]:
    """A 3-D run's numbers that decide whether it is the Stokes flow it stands for: the
    resolution, the estimated Mach number and the density variation the pores' pressure
    differences cause (``g L / c^2``), with the permeability estimated beforehand."""
    cfg = config_3d(parameters)
    geom = geometry_3d(cfg)
    c = cfg.c if cfg.c is not None else solver3d.matched_sound_speed(cfg, geom)
    K = estimated_permeability_3d(cfg, geom)
    U = cfg.U if cfg.drive == "rate" and cfg.U else cfg.g * K / cfg.nu
    out = {"spacings_per_side": geom.Lx / geom.dx, "K_estimate": K, "U_estimate": U,
           "Ma_estimate": U / c, "g_L_over_c2": cfg.g * geom.Lx / (c * c)}
    if geom.pack is not None:
        out["radius_over_dx"] = float(geom.pack.radii.min()) / geom.dx
        gap = geom.pack.narrowest_gap()
        if gap is not None:
            out["throat_spacings"] = gap / geom.dx
        if cfg.deposition:          # the groups of a run by groups (worker/sph/similarity3d.py)
            d = 2.0 * float(geom.pack.radii.mean())
            out["Re"] = U * d / cfg.nu
            out["Pe"] = U * d / cfg.Dc if cfg.Dc > 0 else math.inf
            out["V_cr_over_U"] = cfg.V_cr / U
    return out


def warnings_3d(groups: dict[str, float]) -> list[str]:
    out = []
    if groups.get("radius_over_dx", math.inf) < 4:
        out.append(f"the smallest sphere is {groups['radius_over_dx']:.3g} spacings in radius: "
                   "under 4 the surface is not resolved (more spacings)")
    if groups["g_L_over_c2"] > 0.005:
        out.append(f"g L / c^2 = {groups['g_L_over_c2']:.3g} > 0.005: the density varies by "
                   "more than the Stokes limit allows (lower g, or raise c)")
    if groups["Ma_estimate"] > 0.05:
        out.append(f"estimated Mach number {groups['Ma_estimate']:.3g} > 0.05 (lower g or U)")
    return out


def cost_hours(cost: Cost, settings: Settings) -> float:
    """Estimated CPU-hours of a run (as :func:`backend.crud.quotas.run_hours` reads back)."""
    return cost.expected_s / 3600.0 * settings.sph_threads


def _too_many(n: int, settings: Settings, field: str = "dx") -> ParameterLimitError:
    return ParameterLimitError(field, f"the geometry needs about {n} particles, more than "
                               "this installation accepts", f"at most "
                               f"{settings.sph_max_particles} particles: coarsen the spacing "
                               "or use fewer cells")


def config_from(parameters: dict[str, Any], **service: Any) -> SPHConfig:
    return SPHConfig.from_dict({**parameters, **service})


def estimate_report(cost: Cost, parameters: dict[str, Any]) -> dict[str, Any]:
    if is_3d(parameters):
        groups = groups_3d(parameters)
        warnings = warnings_3d(groups)
    else:
        groups = dimensionless_groups(config_from(parameters))
        warnings = warnings_for(groups)
    return {
        "n_particles": cost.n_particles, "n_fluid": cost.n_fluid, "n_steps": cost.n_steps,
        "dt_s": cost.dt, "particle_steps": cost.particle_steps,
        "throughput_particle_steps_per_s": cost.throughput,
        "throughput_source": cost.throughput_source,
        "expected_minutes": cost.expected_s / 60.0,
        "dimensionless_groups": {k: (v if math.isfinite(v) else None) for k, v in groups.items()},
        "warnings": warnings,
    }


def find_identical(session: Session, sha256: str) -> Simulation | None:
    """The newest run with these parameters that has not failed or been cancelled."""
    return session.scalars(
        select(Simulation).join(Job, Job.id == Simulation.job_id)
        .where(Simulation.parameters_sha256 == sha256,
               Job.status.notin_([JobStatus.failed.value, JobStatus.cancelled.value]))
        .order_by(Simulation.id.desc()).limit(1)).first()


def new_simulation(session: Session, settings: Settings, parameters: dict[str, Any], cost: Cost,
                   *, owner_id: int, parent_id: int | None = None, sweep: Sweep | None = None,
                   sweep_point: dict[str, float] | None = None) -> Simulation:
    """Add a run and its job (flushed, not committed, not published)."""
    job = jobs_crud.new_job(
        session, kind="simulation", task_name=TASK_NAME, parameters=parameters,
        owner_id=owner_id, task_options=cost.time_limits(settings))
    sim = Simulation(
        job=job, parameters=parameters, parameters_sha256=canonical_sha256(parameters),
        estimate=estimate_report(cost, parameters), parent_id=parent_id,
        sweep_id=sweep.id if sweep is not None else None, sweep_point=sweep_point,
        results_path="", n_steps=cost.n_steps, n_particles=cost.n_particles, steps_done=0,
        resumed_from_steps=[], owner_id=owner_id)
    session.add(sim)
    session.flush()
    # The random part keeps a run from finding another run's files when ids are reused (a
    # database rebuilt while the results directory was kept).
    sim.results_path = f"simulations/{sim.id}-{secrets.token_hex(4)}"
    job.parameters = {"simulation_id": sim.id, **parameters}
    return sim


def submit(session: Session, settings: Settings, parameters: dict[str, Any], *, owner_id: int,
           new_run: bool = False, parent_id: int | None = None, name: str = "",
           notes: str = "", groups: dict[str, Any] | None = None) -> tuple[Simulation, bool]:
    """Queue a run, or return an identical existing one; ``(run, existing)``.

    Name, notes and groups describe the run; identity is by parameters alone."""
    cost = estimate(session, settings, parameters)
    if not new_run:
        found = find_identical(session, canonical_sha256(parameters))
        if found is not None:
            return found, True
    quotas.check_runs(session, settings, owner_id, [cost_hours(cost, settings)])
    sim = new_simulation(session, settings, parameters, cost, owner_id=owner_id,
                         parent_id=parent_id)
    sim.name, sim.notes, sim.groups = name, notes, groups
    session.commit()
    jobs_crud.publish_or_remove(session, [sim.job], [sim, sim.job])
    return sim, False


def sweep_points(vary: dict[str, list[float]]) -> list[dict[str, float]]:
    names = list(vary)
    return [dict(zip(names, values)) for values in itertools.product(*(vary[n] for n in names))]


def submit_sweep(session: Session, settings: Settings, name: str, base: dict[str, Any],
                 points: list[tuple[dict[str, float], dict[str, Any], Cost]], vary: dict,
                 *, owner_id: int, base_groups: dict[str, Any] | None = None) -> Sweep:
    """Queue one run per point (validated and costed by the caller); all or nothing.

    With ``base_groups`` the varied names are dimensionless groups; each run records the
    groups it was made from."""
    quotas.check_runs(session, settings, owner_id,
                      [cost_hours(cost, settings) for _point, _parameters, cost in points])
    sweep = Sweep(name=name, base_parameters=base, base_groups=base_groups, varied=vary,
                  n_points=len(points), owner_id=owner_id)
    session.add(sweep)
    session.flush()
    sims = [new_simulation(session, settings, parameters, cost, owner_id=owner_id, sweep=sweep,
                           sweep_point=point) for point, parameters, cost in points]
    if base_groups is not None:
        for sim, (point, _, _) in zip(sims, points):
            sim.groups = {**base_groups, **point}
    session.commit()
    jobs = [s.job for s in sims]
    jobs_crud.publish_or_remove(session, jobs, [*sims, *jobs, sweep])
    return sweep


def list_simulations(session: Session, *, limit: int, offset: int, status: str | None = None,
                     sweep_id: int | None = None) -> tuple[list[Simulation], int]:
    query = select(Simulation).join(Job, Job.id == Simulation.job_id)
    if status:
        query = query.where(Job.status == status)
    if sweep_id is not None:
        query = query.where(Simulation.sweep_id == sweep_id)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = session.scalars(query.order_by(Simulation.id.desc()).limit(limit).offset(offset))
    return list(rows.unique().all()), total


def snapshots(session: Session, simulation_id: int) -> list[SimulationSnapshot]:
    return list(session.scalars(select(SimulationSnapshot)
                                .where(SimulationSnapshot.simulation_id == simulation_id)
                                .order_by(SimulationSnapshot.index)).all())
