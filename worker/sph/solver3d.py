"""3-D steady-permeability solver on periodic sphere packs (issue 17).

The 2-D scheme (spec section 2, :class:`worker.sph.integrator.Solver` with
``integrator = "verlet"``) in 3-D, without concentration or deposition: weakly compressible
continuity with delta-SPH, momentum with the renormalised pressure gradient and the
consistent Laplacian (:mod:`worker.sph.fluid3d`), the linear no-slip extrapolation and the
kernel-weighted Neumann pressure on wall particles, on the lattice of
:mod:`worker.sph.geometry3d`. One velocity Verlet step::

    v += dt/2 a;  x += dt v                      (kick, drift; periodic wrap)
    wall pass (v_w, Neumann weights)             at the new positions
    fluid pass (drho/dt, viscous a)              at the new positions, half-step velocities
    rho += dt drho;  P = c^2 (rho - rho0)
    wall pressure sweeps (Jacobi, 3)
    pressure-gradient pass (stored renormalisation)
    v += dt/2 a
    particle shifting, fluid-volume constraint, drive update

The time step is the 2-D rule (:meth:`SPHConfig.time_step_limits`): the minimum of
``Cr dx / c``, ``viscous_coefficient h^2 / nu`` and ``0.25 sqrt(h / |g|)``. The flow is
driven along +x by a constant body force or held at a superficial velocity by
:class:`~worker.sph.drive.ConstantRate`; ``K = u mu / (rho0 g)`` with ``u`` the superficial
velocity ``sum_fluid v_x m / rho / V`` (V the box volume) and ``g`` the applied force, sampled
every ``sample_every`` steps; ``stop_when_steady`` stops the run by
:class:`~worker.sph.steady.SteadyCriterion`.

For an array of spheres of radius ``a`` in cubes of side ``L`` driven by ``g`` (equivalent to a
mean pressure gradient ``rho0 g``, the force per sphere ``F = rho0 g L^3``), Zick and Homsy's
drag coefficient is ``K_ZH = F / (6 pi mu a U) = L^3 / (6 pi a K)`` (:func:`zick_homsy_drag`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from worker.sph.drive import ConstantForce, ConstantRate
from worker.sph.fluid3d import (
    GRADS_COLUMNS,
    drift_density_3d,
    flow_moments_3d,
    fluid_pass_3d,
    kick_3d,
    kick_drift_3d,
    pair_pass_3d,
    prepare_3d,
    pressure_gradient_3d,
    shift_3d,
    wall_prepare_3d,
)
from worker.sph.geometry3d import Geometry3D, channel_geometry, pack_geometry, signed_distance_of
from worker.sph.kernel import KIND_FLUID
from worker.sph.neighbours import NeighbourList3D
from worker.sph.sphere_packs import cubic_array, random_pack
from worker.sph.steady import SteadyCriterion
from worker.sph.volume_constraint import volume_correction
from worker.sph.walls import wall_pressure_sweep

GEOMETRIES_3D = ("sc", "bcc", "fcc", "random", "channel")
DRIVES_3D = ("force", "rate")
DENSITY_DIFFUSIONS_3D = ("antuono", "molteni")
#: Zick and Homsy (1982), simple-cubic arrays: drag coefficient K at solid fractions c.
ZICK_HOMSY_SC = {0.125: 4.292, 0.343: 15.4, 0.5236: 42.1}


@dataclass
class Config3D:
    """A 3-D steady run. SI units; the flow is driven along +x.

    ``c = None`` takes the matched sound speed ``Cr dx nu / (viscous_coefficient h^2)``, at
    which the acoustic and viscous steps coincide (the 2-D steady recipe's choice). The steady
    state is the discrete Stokes solution when the flow is slow and nearly incompressible:
    choose ``g`` so that the peak Mach number is ~0.01-0.02 *and* ``g L / c^2`` (the relative
    density variation the pores' pressure differences ``~rho0 g L`` cause) is below ~0.005;
    in a low-permeability pack the second bound is the binding one (a random pack driven at a
    Mach number alone went to 20-170 % density errors). ``Result3D`` reports both.
    ``spacings`` (when set) fixes ``dx`` from the cube side (a random pack's is the pack's)
    or the channel gap.
    """

    geometry: str = "sc"               # "sc", "bcc", "fcc" (one unit cell), "random", "channel"
    solid_fraction: float = 0.125      # cubic arrays
    L: float = 1.0e-4                  # cell (cube) side of a cubic array, m
    n_beads: int = 8                   # random pack
    r_min: float = 7.5e-5
    r_max: float = 8.5e-5
    porosity: float = 0.4
    seed: int = 1
    channel_gap: float = 1.0e-4        # plate spacing (channel)
    dx: float = 5.0e-6                 # requested spacing (adjusted to whole spacings)
    spacings: int | None = None        # or: spacings per cube side (pack) / across the gap
    h_factor: float = 2.5              # h = h_factor dx
    wall_depth_factor: float = 1.0     # walls fill this many h below a surface
    crevice_share: float = 0.3         # pack fluid sites with less fluid kernel share: walls
    rho0: float = 1.0e3
    mu: float = 1.0e-3
    c: float | None = None             # artificial sound speed (None: matched, see above)
    Cr: float = 0.3
    viscous_coefficient: float = 0.04  # dt_viscous = coef h^2 / nu (the 2-D default)
    g: float = 1.0e-2                  # body force along +x (drive "force"; "rate": first guess)
    drive: str = "force"
    U: float | None = None             # target superficial velocity (drive "rate")
    drive_response_time: float | None = None  # rate controller t_c (default: 2 L / c, 50 dt)
    delta: float = 0.1                 # delta-SPH coefficient
    density_diffusion: str = "antuono"
    shift_A: float = 2.0               # particle shifting coefficient (0: off)
    volume_correction: bool = True
    wall_iterations: int = 3
    wall_extrapolation_cap: float = 3.0
    skin_factor: float = 0.1
    t_end: float = 1.0e-2              # ceiling on the simulated time
    sample_every: int = 10             # steps between K samples
    stop_when_steady: bool = False
    steady_tolerance: float = 0.002
    steady_window: float = 0.25
    steady_min_time: float = 0.0

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first invalid field."""
        def need(ok: bool, name: str, what: str) -> None:
            if not ok:
                raise ValueError(f"{name} {what}, got {getattr(self, name)!r}")

        need(self.geometry in GEOMETRIES_3D, "geometry", f"must be one of {GEOMETRIES_3D}")
        need(self.drive in DRIVES_3D, "drive", f"must be one of {DRIVES_3D}")
        need(self.density_diffusion in DENSITY_DIFFUSIONS_3D, "density_diffusion",
             f"must be one of {DENSITY_DIFFUSIONS_3D}")
        for name in ("L", "dx", "rho0", "mu", "Cr", "viscous_coefficient", "t_end",
                     "channel_gap"):
            need(getattr(self, name) > 0, name, "must be > 0")
        need(0.0 < self.solid_fraction < 0.75, "solid_fraction", "must be in (0, 0.75)")
        need(self.h_factor >= 1.5, "h_factor", "must be >= 1.5")
        need(self.wall_depth_factor >= 1.0, "wall_depth_factor", "must be >= 1")
        need(0.0 <= self.crevice_share < 0.5, "crevice_share", "must be in [0, 0.5)")
        need(self.c is None or self.c > 0, "c", "must be > 0 or None")
        need(self.spacings is None or self.spacings >= 1, "spacings", "must be >= 1 or None")
        need(self.drive != "force" or self.g != 0, "g", "must be non-zero with drive 'force'")
        need(self.drive != "rate" or (self.U is not None and self.U > 0), "U",
             "must be > 0 with drive 'rate'")
        need(self.delta >= 0, "delta", "must be >= 0")
        need(self.shift_A >= 0, "shift_A", "must be >= 0")
        need(self.wall_iterations >= 1, "wall_iterations", "must be >= 1")
        need(self.wall_extrapolation_cap > 0, "wall_extrapolation_cap", "must be > 0")
        need(self.skin_factor >= 0, "skin_factor", "must be >= 0")
        need(self.sample_every >= 1, "sample_every", "must be >= 1")
        need(self.steady_tolerance > 0, "steady_tolerance", "must be > 0")
        need(0.0 < self.steady_window <= 1.0, "steady_window", "must be in (0, 1]")
        if self.geometry == "random":
            need(self.n_beads >= 2, "n_beads", "must be >= 2")
            need(0.0 < self.r_min <= self.r_max, "r_min", "must be in (0, r_max]")
            need(0.1 <= self.porosity < 1.0, "porosity", "must be in [0.1, 1)")

    @property
    def nu(self) -> float:
        return self.mu / self.rho0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def build_geometry(cfg: Config3D) -> Geometry3D:
    """The particle geometry the configuration names (``spacings``, when set, fixes the
    spacing from the cube side or the gap: a random pack's cube side is the pack's)."""
    if cfg.geometry == "channel":
        dx = cfg.channel_gap / cfg.spacings if cfg.spacings else cfg.dx
        return channel_geometry(cfg.channel_gap, dx, h_factor=cfg.h_factor,
                                wall_depth_factor=cfg.wall_depth_factor)
    if cfg.geometry == "random":
        pack = random_pack(cfg.n_beads, cfg.r_min, cfg.r_max, cfg.porosity, cfg.seed)
    else:
        pack = cubic_array(cfg.geometry, cfg.solid_fraction, cfg.L)
    dx = pack.L / cfg.spacings if cfg.spacings else cfg.dx
    return pack_geometry(pack, dx, cfg.h_factor, cfg.wall_depth_factor, cfg.crevice_share)


def time_step_limits(cfg: Config3D, geom: Geometry3D, c: float) -> dict[str, float]:
    """The 2-D rule (``SPHConfig.time_step_limits``) at the geometry's spacing."""
    limits = {"acoustic": cfg.Cr * geom.dx / c,
              "viscous": cfg.viscous_coefficient * geom.h ** 2 / cfg.nu}
    if cfg.drive == "force":
        limits["body_force"] = 0.25 * math.sqrt(geom.h / abs(cfg.g))
    return limits


def matched_sound_speed(cfg: Config3D, geom: Geometry3D) -> float:
    """The sound speed at which ``Cr dx / c`` equals the viscous step."""
    return cfg.Cr * geom.dx * cfg.nu / (cfg.viscous_coefficient * geom.h ** 2)


def zick_homsy_drag(K: float, L: float, a: float) -> float:
    """Zick and Homsy's ``K_ZH = F / (6 pi mu a U)`` of a cubic cell of side ``L`` holding one
    sphere of radius ``a`` (per sphere: divide ``L^3`` by the spheres per cell) from the
    permeability ``K``: ``F = mu U L^3 / K`` (force balance)."""
    return L ** 3 / (6.0 * math.pi * a * K)


@dataclass
class State3D:
    """Everything that evolves."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vz: np.ndarray
    rho: np.ndarray
    P: np.ndarray
    kind: np.ndarray
    mass: np.ndarray
    nsx: np.ndarray
    nsy: np.ndarray
    nsz: np.ndarray
    sd: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    az: np.ndarray
    step: int = 0

    @classmethod
    def initial(cls, cfg: Config3D, geom: Geometry3D) -> State3D:
        n = geom.n_total
        return cls(x=geom.x.copy(), y=geom.y.copy(), z=geom.z.copy(), vx=np.zeros(n),
                   vy=np.zeros(n), vz=np.zeros(n), rho=np.full(n, cfg.rho0), P=np.zeros(n),
                   kind=geom.kind.copy(), mass=np.full(n, cfg.rho0 * geom.dx ** 3),
                   nsx=geom.nx.copy(), nsy=geom.ny.copy(), nsz=geom.nz.copy(),
                   sd=geom.sd.copy(), ax=np.zeros(n), ay=np.zeros(n), az=np.zeros(n))


@dataclass
class Result3D:
    """What a run returns: the K series and the run's numbers."""

    t: np.ndarray
    K: np.ndarray
    max_speed: np.ndarray
    max_density_error: np.ndarray
    fluid_mass: np.ndarray
    steps: int
    steady: bool
    wall_time: float
    n_particles: int
    n_fluid: int
    dt: float
    c: float
    bhat_fallbacks: int

    @property
    def K_final(self) -> float:
        return float(self.K[-1])

    @property
    def particle_steps_per_s(self) -> float:
        return self.n_particles * self.steps / self.wall_time if self.wall_time > 0 else 0.0


class Solver3D:
    """Holds the state, scratch arrays and neighbour list; :meth:`step` advances by ``dt``."""

    def __init__(self, cfg: Config3D, geom: Geometry3D | None = None) -> None:
        cfg.validate()
        self.cfg = cfg
        self.geom = build_geometry(cfg) if geom is None else geom
        g = self.geom
        self.state = State3D.initial(cfg, g)
        self.c = matched_sound_speed(cfg, g) if cfg.c is None else float(cfg.c)
        self.c2 = self.c * self.c
        self.dt = min(time_step_limits(cfg, g, self.c).values())
        self.h = g.h
        self.drive: ConstantForce | ConstantRate
        if cfg.drive == "force":
            self.drive = ConstantForce(cfg.g)
        else:
            assert cfg.U is not None
            t_c = cfg.drive_response_time or max(2.0 * g.Lx / self.c, 50.0 * self.dt)
            g_max = g.h * (0.25 / self.dt) ** 2
            self.drive = ConstantRate(cfg.U, cfg.g, t_c, g_max)
        n = g.n_total

        def z() -> np.ndarray:
            return np.zeros(n)

        self.vol, self.drho = z(), z()
        self.vwx, self.vwy, self.vwz = z(), z(), z()
        self.base, self.den, self.Ptmp = z(), z(), z()
        self.grads = np.zeros((n, GRADS_COLUMNS))
        self.lren = np.zeros((n, 6))
        self.gradrho = np.zeros((n, 3))
        self.status = np.zeros(n, np.int64)
        self.pair_w = np.zeros(0)
        self.antuono = cfg.density_diffusion == "antuono" and cfg.delta > 0.0
        self.nlist = NeighbourList3D(g.Lx, g.Ly, g.Lz, g.h, cfg.skin_factor * g.h)
        self.nlist.build(self.state.x, self.state.y, self.state.z)
        self._fluid = self.state.kind == KIND_FLUID
        self._rates()            # accelerations of the initial state

    # ------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.state.step * self.dt

    def superficial_velocity(self) -> float:
        s = self.state
        return flow_moments_3d(s.vx, s.vy, s.vz, s.rho, s.mass, s.kind, self.cfg.rho0)[0] \
            / self.geom.volume

    def permeability(self) -> float:
        """``K = u mu / (rho0 g)`` with the force applied in the last step."""
        return self.superficial_velocity() * self.cfg.mu / (self.cfg.rho0 * self.drive.g)

    def _wall_pass(self) -> None:
        cfg, s, g = self.cfg, self.state, self.geom
        prepare_3d(s.rho, s.kind, s.mass, s.P, cfg.rho0, self.c2, self.vol)
        # fluid particles' distances to the surface (the walls' are fixed)
        f = self._fluid
        sd, nx, ny, nz = (np.empty(int(f.sum())) for _ in range(4))
        signed_distance_of(g, s.x[f], s.y[f], s.z[f], sd, nx, ny, nz)
        s.sd[f] = sd
        ptr, idx = self.nlist.ptr, self.nlist.idx
        if self.pair_w.size != idx.size:
            self.pair_w = np.zeros(idx.size)
        wall_prepare_3d(s.x, s.y, s.z, s.vx, s.vy, s.vz, self.vol, s.kind, s.sd, s.nsx, s.nsy,
                        s.nsz, ptr, idx, g.Lx, g.Ly, g.Lz, g.h, g.dx, cfg.wall_extrapolation_cap,
                        cfg.rho0, self.drive.g, 0.0, 0.0, self.vwx, self.vwy, self.vwz,
                        self.base, self.den, self.pair_w)

    def _fluid_pass(self) -> None:
        cfg, s, g = self.cfg, self.state, self.geom
        ptr, idx = self.nlist.ptr, self.nlist.idx
        # fluid rows of pair_w: the pair weights w_j F of this step (wall rows: the walls')
        pair_pass_3d(s.x, s.y, s.z, s.rho, self.vol, s.kind, ptr, idx, g.Lx, g.Ly, g.Lz, g.h,
                     self.antuono, self.gradrho, self.pair_w)
        fluid_pass_3d(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.rho, self.vol, s.kind, self.vwx,
                      self.vwy, self.vwz, ptr, idx, self.pair_w, g.Lx, g.Ly, g.Lz, g.h, self.c,
                      cfg.mu, self.drive.g, 0.0, 0.0, cfg.delta, self.gradrho, s.ax, s.ay,
                      s.az, self.drho, self.grads, self.lren, self.status)

    def _wall_pressure(self) -> None:
        s = self.state
        ptr, idx = self.nlist.ptr, self.nlist.idx
        P, Pt = s.P, self.Ptmp
        for _ in range(self.cfg.wall_iterations):
            wall_pressure_sweep(P, Pt, s.kind, ptr, idx, self.base, self.den, self.pair_w)
            P, Pt = Pt, P
        if P is not s.P:
            s.P[:] = P

    def _pressure_pass(self) -> None:
        s, g = self.state, self.geom
        pressure_gradient_3d(s.x, s.y, s.z, s.rho, s.P, s.kind, self.nlist.ptr,
                             self.nlist.idx, self.pair_w, g.Lx, g.Ly, g.Lz, self.lren, s.ax,
                             s.ay, s.az, self.grads)

    def _rates(self) -> None:
        """All accelerations at the current state (the start of a run)."""
        self._wall_pass()
        self._fluid_pass()
        self._wall_pressure()
        self._pressure_pass()

    def step(self) -> None:
        """One velocity Verlet step (module docstring)."""
        cfg, s, g = self.cfg, self.state, self.geom
        dt = self.dt
        kick_drift_3d(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.kind, s.ax, s.ay, s.az, 0.5 * dt, dt,
                      g.Lx, g.Ly, g.Lz)
        self.nlist.update(s.x, s.y, s.z)
        self._wall_pass()
        self._fluid_pass()
        drift_density_3d(s.rho, s.P, s.kind, self.drho, dt, cfg.rho0, self.c2)
        self._wall_pressure()
        self._pressure_pass()
        kick_3d(s.vx, s.vy, s.vz, s.kind, s.ax, s.ay, s.az, 0.5 * dt)
        if cfg.shift_A > 0.0:
            umax = flow_moments_3d(s.vx, s.vy, s.vz, s.rho, s.mass, s.kind, cfg.rho0)[1]
            shift_3d(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.rho, s.P, s.kind, self.grads,
                     cfg.shift_A, g.h, dt, umax, g.Lx, g.Ly, g.Lz, self.c2, cfg.rho0,
                     0.05 * g.h)
        if cfg.volume_correction:
            volume_correction(s.rho, s.P, s.kind, s.mass, cfg.rho0, self.c2)
        self.nlist.update(s.x, s.y, s.z)
        s.step += 1
        self.drive.update(self.superficial_velocity(), dt)

    def sample(self, g_applied: float | None = None) -> dict[str, float]:
        """The run's scalar diagnostics now (one row of the series): ``t``, ``K`` (with the
        force ``g_applied`` of the last step, by default the drive's), ``max_speed``,
        ``max_density_error``, ``fluid_mass`` and ``U`` (the superficial velocity)."""
        cfg, s = self.cfg, self.state
        g = self.drive.g if g_applied is None else g_applied
        sx, smax, de, mf = flow_moments_3d(s.vx, s.vy, s.vz, s.rho, s.mass, s.kind, cfg.rho0)
        u = sx / self.geom.volume
        return {"t": self.time, "K": u * cfg.mu / (cfg.rho0 * g), "max_speed": smax,
                "max_density_error": de, "fluid_mass": mf, "U": u}

    def run(self, max_steps: int | None = None) -> Result3D:
        """Step to ``t_end`` (or ``max_steps``), sampling K every ``sample_every`` steps;
        with ``stop_when_steady`` stop once the steady criterion holds."""
        cfg, s = self.cfg, self.state
        n_steps = math.ceil(cfg.t_end / self.dt - 1e-9)
        if max_steps is not None:
            n_steps = min(n_steps, max_steps)
        crit = SteadyCriterion(tolerance=cfg.steady_tolerance, window=cfg.steady_window,
                               min_time=cfg.steady_min_time)
        ts: list[float] = []
        Ks: list[float] = []
        vmax: list[float] = []
        derr: list[float] = []
        mass: list[float] = []
        steady = False
        t0 = time.perf_counter()
        for _ in range(n_steps):
            g_applied = self.drive.g
            self.step()
            if s.step % cfg.sample_every == 0:
                row = self.sample(g_applied)
                ts.append(row["t"])
                Ks.append(row["K"])
                vmax.append(row["max_speed"])
                derr.append(row["max_density_error"])
                mass.append(row["fluid_mass"])
                if not np.isfinite(Ks[-1]):
                    raise FloatingPointError(f"the run diverged at step {s.step}")
                if cfg.stop_when_steady:
                    tt = np.asarray(ts)
                    if crit.judge(tt, np.asarray(Ks), np.zeros(tt.size)).levelled:
                        steady = True
                        break
        wall = time.perf_counter() - t0
        fallbacks = int(np.count_nonzero((self.status != 0) & self._fluid))
        return Result3D(t=np.asarray(ts), K=np.asarray(Ks), max_speed=np.asarray(vmax),
                        max_density_error=np.asarray(derr), fluid_mass=np.asarray(mass),
                        steps=s.step, steady=steady, wall_time=wall,
                        n_particles=self.geom.n_total, n_fluid=self.geom.n_fluid, dt=self.dt,
                        c=self.c, bhat_fallbacks=fallbacks)
