"""3-D solver on periodic sphere packs (issue 17): steady permeability, and deposition.

The 2-D scheme (spec section 2, :class:`worker.sph.integrator.Solver` with
``integrator = "verlet"``) in 3-D: weakly compressible
continuity with delta-SPH, momentum with the renormalised pressure gradient and the
consistent Laplacian (:mod:`worker.sph.fluid3d`), the linear no-slip extrapolation and the
kernel-weighted Neumann pressure on wall particles, on the lattice of
:mod:`worker.sph.geometry3d`. One velocity Verlet step::

    v += dt/2 a;  x += dt v                      (kick, drift; periodic wrap)
    wall pass (v_w, Neumann weights)             at the new positions
    pair + fluid pass (viscous a), drho/dt       at the new positions, half-step velocities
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

Deposition (``Config3D.deposition``, off by default; docs/sph3d.md "Deposition in 3-D"):
the 2-D scheme with the "paper" wall condition. ``C`` is a Lagrangian label with diffusion
``Dc`` (the fluid pass's ``dC``); after ``spinup_time`` a particle that leaves through
``x = Lx`` re-enters carrying ``C_in``; at the end of a step, every ``deposition_every``
steps, re-entrainment, the three-condition rule (``|v|`` of all three components), enclosed
fluid and sealed pockets of :mod:`worker.sph.deposition` (their ``*_3d`` kernels) convert
particles, decided on the state before any conversion. Deposits are immobile solids: the
Neumann pressure (fluid-only extrapolation where they see fluid), their own velocity in the
no-slip sums (a new deposit's ramped to zero over ``capture_relax_time``), the pair
viscosity ``deposit_pair_viscosity_ratio mu`` with the fluid
(:func:`~worker.sph.fluid3d.deposit_prepare_3d`,
:func:`~worker.sph.fluid3d.pair_fluid_pass_3d`).
With deposition on, the viscous step (and the matched sound speed) is at the pair
viscosity, as ``SPHConfig.time_step_limits``.

For an array of spheres of radius ``a`` in cubes of side ``L`` driven by ``g`` (equivalent to a
mean pressure gradient ``rho0 g``, the force per sphere ``F = rho0 g L^3``), Zick and Homsy's
drag coefficient is ``K_ZH = F / (6 pi mu a U) = L^3 / (6 pi a K)`` (:func:`zick_homsy_drag`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from worker.sph.config import (
    PAIR_VISCOSITIES,
    WALL_CONDITIONS,
    capture_relax_step_count,
    hysteresis_step_counts,
    pair_viscosity_ratio,
)
from worker.sph.deposition import (
    deposition_candidates_3d,
    enclosed_fluid_3d,
    nearest_solid_3d,
    relax_new_deposits_3d,
    release_candidates_3d,
    sealed_pockets_3d,
)
from worker.sph.drive import ConstantForce, ConstantRate
from worker.sph.fluid3d import (
    GRADS_COLUMNS,
    density_rate_3d,
    deposit_prepare_3d,
    drift_density_3d,
    flow_moments_3d,
    fluid_normals_3d,
    kick_3d,
    kick_drift_3d,
    pair_fluid_pass_3d,
    prepare_3d,
    pressure_gradient_3d,
    shift_3d,
    wall_prepare_3d,
)
from worker.sph.geometry3d import Geometry3D, channel_geometry, pack_geometry, signed_distance_of
from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID, KIND_WALL
from worker.sph.neighbours import NeighbourList3D
from worker.sph.sphere_packs import cubic_array, random_pack
from worker.sph.steady import SteadyCriterion
from worker.sph.volume_constraint import volume_correction
from worker.sph.wall_fit3d import (
    FIT_COLUMNS,
    FIT_COND_MIN,
    FIT_OWN_DEPTH,
    surface_curvature,
    wall_fit_apply_3d,
    wall_fit_pressure_3d,
    wall_fit_pressure_apply_3d,
    wall_fit_velocity_3d,
)
from worker.sph.walls import wall_pressure_sweep

GEOMETRIES_3D = ("sc", "bcc", "fcc", "random", "channel")
DRIVES_3D = ("force", "rate")
DENSITY_DIFFUSIONS_3D = ("antuono", "molteni")
#: Applications of the deposition rules between sealed-pocket checks (2-D's value).
SEAL_CHECK_EVERY = 25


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
    or the channel gap. ``wall_condition``: ``"paper"`` (the linear, capped extrapolation)
    or ``"surface"`` (the second-order fit of :mod:`worker.sph.wall_fit3d`; cubic arrays
    and the channel, without deposition). The asphaltene fields are ``SPHConfig``'s (names, meanings,
    defaults), but ``deposition`` is off by default.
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
    crevice_share: float = 0.45        # pack fluid sites with less fluid kernel share: walls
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
    wall_condition: str = "paper"      # "surface": grain walls fitted to second order
    wall_extrapolation_cap: float = 3.0
    skin_factor: float = 0.1
    t_end: float = 1.0e-2              # ceiling on the simulated time
    sample_every: int = 10             # steps between K samples
    stop_when_steady: bool = False
    steady_tolerance: float = 0.002
    steady_window: float = 0.25
    steady_min_time: float = 0.0
    # --- asphaltene (SPHConfig's fields, names and defaults; deposition off by default) ----
    Dc: float = 1.0e-13                # floc diffusivity, m2/s
    C_in: float = 1.0                  # injected concentration (outputs use C / C_in)
    C_cr_ratio: float = 0.5            # C_cr = C_cr_ratio C_in
    V_cr: float = 2.0e-4               # critical speed for deposition
    capture_factor: float = 1.0        # capture distance = capture_factor h (<= 1)
    deposit_viscosity_factor: float = 10.0
    deposit_pair_viscosity: str = "harmonic"  # fluid-deposit pair: "harmonic" / "arithmetic"
    enclosed_share: float = 0.3        # fluid next to a deposit with less fluid share joins it
    seal_pockets: bool = True          # fluid cut off from every flow path joins the deposit
    capture_time: float | None = None  # s: attachment at rate 1 / capture_time (None: at once)
    capture_relax_time: float | None = None  # s over which a new deposit's velocity goes to 0
    deposition: bool = False           # off: the steady permeability run of issue 17
    deposition_every: int = 1          # apply the rules every this many steps
    reentrainment: bool = False
    V_release: float | None = None     # release speed (default 2 V_cr)
    release_exposure: float = 0.25     # minimum fluid share of a released deposit's kernel sum
    deposit_min_age: float | None = None  # s before a deposit may be released (h / V_release)
    recapture_delay: float | None = None  # s before a released particle may deposit again
    spinup_time: float = 0.0           # flow establishment before injection starts
    inject: bool = True                # inflow concentration rule (with deposition)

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
        need(self.wall_condition in WALL_CONDITIONS, "wall_condition",
             f"must be one of {WALL_CONDITIONS}")
        need(not (self.wall_condition == "surface" and self.deposition), "wall_condition",
             "'surface' is not available with deposition in 3-D yet (deposits have no fit "
             "there); use 'paper'")
        need(not (self.wall_condition == "surface" and self.geometry == "random"),
             "wall_condition", "'surface' is not available for random packs yet (a 4-bead "
             "pack diverged at step 860 with it); use 'paper'")
        need(self.wall_extrapolation_cap > 0, "wall_extrapolation_cap", "must be > 0")
        need(self.skin_factor >= 0, "skin_factor", "must be >= 0")
        need(self.sample_every >= 1, "sample_every", "must be >= 1")
        need(self.steady_tolerance > 0, "steady_tolerance", "must be > 0")
        need(0.0 < self.steady_window <= 1.0, "steady_window", "must be in (0, 1]")
        need(self.Dc >= 0, "Dc", "must be >= 0")
        need(self.C_in > 0, "C_in", "must be > 0")
        need(self.C_cr_ratio >= 0, "C_cr_ratio", "must be >= 0")
        need(self.V_cr >= 0, "V_cr", "must be >= 0")
        need(0.0 < self.capture_factor <= 1.0, "capture_factor",
             "must be in (0, 1] (the neighbour list reaches h)")
        need(self.deposit_viscosity_factor > 0, "deposit_viscosity_factor", "must be > 0")
        need(self.deposit_pair_viscosity in PAIR_VISCOSITIES, "deposit_pair_viscosity",
             f"must be one of {PAIR_VISCOSITIES}")
        need(0.0 <= self.enclosed_share < 0.5, "enclosed_share", "must be in [0, 0.5) (0: off)")
        need(self.capture_time is None or self.capture_time > 0, "capture_time",
             "must be > 0 (or None: capture at once)")
        need(self.capture_relax_time is None or self.capture_relax_time >= 0,
             "capture_relax_time", "must be >= 0 or None")
        need(self.deposition_every >= 1, "deposition_every", "must be >= 1")
        need(self.V_release is None or self.V_release >= self.V_cr, "V_release",
             "must be >= V_cr (release above the capture speed) or None")
        need(0.0 <= self.release_exposure <= 1.0, "release_exposure", "must be in [0, 1]")
        for name in ("deposit_min_age", "recapture_delay"):
            need(getattr(self, name) is None or getattr(self, name) >= 0, name,
                 "must be >= 0 or None")
        need(self.spinup_time >= 0, "spinup_time", "must be >= 0")
        if self.geometry == "random":
            need(self.n_beads >= 2, "n_beads", "must be >= 2")
            need(0.0 < self.r_min <= self.r_max, "r_min", "must be in (0, r_max]")
            need(0.1 <= self.porosity < 1.0, "porosity", "must be in [0.1, 1)")

    @property
    def nu(self) -> float:
        return self.mu / self.rho0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def C_cr(self) -> float:
        return self.C_cr_ratio * self.C_in

    @property
    def v_release(self) -> float:
        return self.V_release if self.V_release is not None else 2.0 * self.V_cr

    @property
    def deposit_pair_viscosity_ratio(self) -> float:
        """A fluid-deposit pair's viscosity over ``mu`` (``SPHConfig``'s property)."""
        return pair_viscosity_ratio(self.deposit_viscosity_factor, self.deposit_pair_viscosity)

    @property
    def viscosity_ratio_max(self) -> float:
        """The largest pair viscosity over ``mu`` the step must resolve: the fluid-deposit
        pair's with deposition on (``SPHConfig.time_step_limits``), else 1."""
        return max(self.deposit_pair_viscosity_ratio, 1.0) if self.deposition else 1.0


def requested_spacing(cfg: Config3D, side: float) -> float:
    """The spacing asked for along ``side`` (the cube side or the channel gap): ``side /
    spacings`` when ``spacings`` is set, else ``dx``; the geometry then rounds it to whole
    spacings (:func:`worker.sph.geometry3d.cube_spacing` for a cube)."""
    return side / cfg.spacings if cfg.spacings else cfg.dx


def build_geometry(cfg: Config3D) -> Geometry3D:
    """The particle geometry the configuration names (``spacings``, when set, fixes the
    spacing from the cube side or the gap: a random pack's cube side is the pack's)."""
    if cfg.geometry == "channel":
        dx = requested_spacing(cfg, cfg.channel_gap)
        return channel_geometry(cfg.channel_gap, dx, h_factor=cfg.h_factor,
                                wall_depth_factor=cfg.wall_depth_factor)
    if cfg.geometry == "random":
        pack = random_pack(cfg.n_beads, cfg.r_min, cfg.r_max, cfg.porosity, cfg.seed)
    else:
        pack = cubic_array(cfg.geometry, cfg.solid_fraction, cfg.L)
    dx = requested_spacing(cfg, pack.L)
    return pack_geometry(pack, dx, cfg.h_factor, cfg.wall_depth_factor, cfg.crevice_share)


def time_step_limits(cfg: Config3D, dx: float, h: float, c: float) -> dict[str, float]:
    """The 2-D rule (``SPHConfig.time_step_limits``) at the geometry's spacing ``dx`` and
    kernel radius ``h``: with deposition on, the viscous limit at the fluid-deposit pair
    viscosity (deposits are immobile, so the deposit's own viscosity does not enter) and the
    diffusion limit of ``Dc``."""
    limits = {"acoustic": cfg.Cr * dx / c,
              "viscous": cfg.viscous_coefficient * h ** 2 / (cfg.nu * cfg.viscosity_ratio_max)}
    if cfg.drive == "force":
        limits["body_force"] = 0.25 * math.sqrt(h / abs(cfg.g))
    if cfg.deposition and cfg.Dc > 0:
        limits["diffusion"] = 0.125 * h ** 2 / cfg.Dc
    return limits


def matched_sound_speed(cfg: Config3D, geom: Geometry3D) -> float:
    """The sound speed at which ``Cr dx / c`` equals the viscous step (with deposition on,
    the step at the pair viscosity, as ``SPHConfig.matched_sound_speed``)."""
    return (cfg.Cr * geom.dx * cfg.nu * cfg.viscosity_ratio_max
            / (cfg.viscous_coefficient * geom.h ** 2))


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
    C: np.ndarray            # concentration (a Lagrangian label, with diffusion Dc)
    changed_at: np.ndarray   # step of each particle's last change of kind (-1: never)
    step: int = 0

    @classmethod
    def initial(cls, cfg: Config3D, geom: Geometry3D) -> State3D:
        n = geom.n_total
        return cls(x=geom.x.copy(), y=geom.y.copy(), z=geom.z.copy(), vx=np.zeros(n),
                   vy=np.zeros(n), vz=np.zeros(n), rho=np.full(n, cfg.rho0), P=np.zeros(n),
                   kind=geom.kind.copy(), mass=np.full(n, cfg.rho0 * geom.dx ** 3),
                   nsx=geom.nx.copy(), nsy=geom.ny.copy(), nsz=geom.nz.copy(),
                   sd=geom.sd.copy(), ax=np.zeros(n), ay=np.zeros(n), az=np.zeros(n),
                   C=np.zeros(n), changed_at=np.full(n, -1, np.int64))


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
    deposits: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def K_final(self) -> float:
        return float(self.K[-1])

    @property
    def particle_steps_per_s(self) -> float:
        return self.n_particles * self.steps / self.wall_time if self.wall_time > 0 else 0.0


class Solver3D:
    """Holds the state, scratch arrays and neighbour list; :meth:`step` advances by ``dt``.

    With ``cfg.deposition`` the step ends with the 2-D deposition scheme (module notes,
    "Deposition"): after ``spinup_steps`` the inflow carries ``C_in`` and the rules of
    :mod:`worker.sph.deposition` (their ``*_3d`` kernels) apply every ``deposition_every``
    steps; the counters ``deposits_made``, ``deposits_released``, ``deposits_enclosed``,
    ``deposits_sealed`` are as in the 2-D :class:`~worker.sph.integrator.Solver`.
    Deposits laid in ``state`` by hand (tests) are taken as they are.
    """

    def __init__(self, cfg: Config3D, geom: Geometry3D | None = None,
                 state: State3D | None = None) -> None:
        cfg.validate()
        self.cfg = cfg
        self.geom = build_geometry(cfg) if geom is None else geom
        g = self.geom
        self.state = State3D.initial(cfg, g) if state is None else state
        self.c = matched_sound_speed(cfg, g) if cfg.c is None else float(cfg.c)
        self.c2 = self.c * self.c
        self.dt = min(time_step_limits(cfg, g.dx, g.h, self.c).values())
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

        self.vol, self.drho, self.div = z(), z(), z()
        self.vwx, self.vwy, self.vwz = z(), z(), z()
        self.base, self.den, self.Ptmp = z(), z(), z()
        self.grads = np.zeros((n, GRADS_COLUMNS))
        self.lren = np.zeros((n, 6))
        self.gradrho = np.zeros((n, 3))
        self.status = np.zeros(n, np.int64)
        self.pair_w = np.zeros(0)
        self.antuono = cfg.density_diffusion == "antuono" and cfg.delta > 0.0
        # wall_condition "surface": curvature, fits and their coverage (wall_fit3d)
        self.fitted = cfg.wall_condition == "surface"
        self.kappa = (surface_curvature(g.pack.centres, g.pack.radii, g.pack.L, g.x, g.y, g.z)
                      if self.fitted and g.pack is not None else z())
        self.fit_coef = np.zeros((n if self.fitted else 0, FIT_COLUMNS))
        self.fit_pcoef = np.zeros((n if self.fitted else 0, 4))
        self.fit_n = np.zeros(n if self.fitted else 0, np.int64)
        self.wall_rows = np.flatnonzero(self.state.kind == KIND_WALL).astype(np.int64)
        # deposition: the pair viscosity, concentration rates, the rules' scratch
        self.mu_dep = cfg.deposit_pair_viscosity_ratio
        self.conc = cfg.deposition and cfg.Dc > 0.0
        self.dC, self.dmin = z(), z()
        self.fluid_share, self.vbx, self.vby, self.vbz = z(), z(), z(), z()
        self.flag = np.zeros(n, np.bool_)
        self.pocket = np.zeros(n, np.bool_)
        self.relax_steps = capture_relax_step_count(cfg.capture_relax_time, g.h, self.c,
                                                    self.dt)
        self.p_capture = (min(1.0, cfg.deposition_every * self.dt / cfg.capture_time)
                          if cfg.capture_time else 1.0)
        self.min_age_steps, self.recapture_steps = hysteresis_step_counts(
            cfg.deposit_min_age, cfg.recapture_delay, g.h, cfg.v_release, self.dt)
        self.spinup_steps = math.ceil(cfg.spinup_time / self.dt - 1e-9)
        self.deposits_made = 0
        self.deposits_released = 0
        self.deposits_enclosed = 0
        self.deposits_sealed = 0
        self.nlist = NeighbourList3D(g.Lx, g.Ly, g.Lz, g.h, cfg.skin_factor * g.h)
        # the largest separation of a listed pair: the passes' rows at least this far inside
        # every face need no minimum image (fluid3d._interior)
        self.margin = g.h + 2.0 * self.nlist.skin
        s = self.state
        self.nlist.build(s.x, s.y, s.z)
        self.kinds_changed()
        unset = (s.kind == KIND_DEPOSIT) & (s.nsx == 0.0) & (s.nsy == 0.0) & (s.nsz == 0.0)
        if unset.any():   # deposits laid by hand without a normal: (10) from the fluid
            fluid_normals_3d(s.x, s.y, s.z, s.mass / s.rho, s.kind, self.nlist.ptr,
                             self.nlist.idx, g.Lx, g.Ly, g.Lz, g.h, s.nsx, s.nsy, s.nsz, unset)
        self._rates()            # accelerations of the initial state

    # ------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.state.step * self.dt

    @property
    def injection_time(self) -> float:
        """Time since injection started (negative during the spin-up; ``time`` without one)."""
        return (self.state.step - self.spinup_steps) * self.dt

    @property
    def injecting(self) -> bool:
        """Whether the inflow carries ``C_in`` now (deposition on, ``inject``, spun up)."""
        return (self.cfg.deposition and self.cfg.inject
                and self.state.step >= self.spinup_steps)

    @property
    def n_deposits(self) -> int:
        return int(self._dep_rows.size)

    def kinds_changed(self) -> None:
        """Refresh the masks that follow the particles' kinds."""
        kind = self.state.kind
        self._fluid = kind == KIND_FLUID
        self._dep_rows = np.flatnonzero(kind == KIND_DEPOSIT)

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
        # fluid particles' distances to the surface (the walls' are fixed; a deposit keeps
        # the one it had when captured: its analytic distance, as 2-D gives it)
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
        if self.fitted:
            wall_fit_velocity_3d(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.P, self.vol, s.kind, s.sd,
                                 s.nsx, s.nsy, s.nsz, self.kappa, ptr, idx, g.Lx, g.Ly, g.Lz,
                                 g.h, cfg.mu, cfg.rho0, self.drive.g, 0.0, 0.0, FIT_COND_MIN,
                                 self.wall_rows, self.fit_coef, self.fit_n)
            wall_fit_apply_3d(s.x, s.y, s.z, s.kind, s.sd, s.nsx, s.nsy, s.nsz, self.kappa,
                              ptr, idx, g.Lx, g.Ly, g.Lz, g.h, FIT_OWN_DEPTH * g.dx,
                              self.wall_rows, self.fit_coef, self.fit_n, self.vwx, self.vwy,
                              self.vwz)
        if self._dep_rows.size:
            deposit_prepare_3d(s.x, s.y, s.z, s.vx, s.vy, s.vz, self.vol, s.kind, s.nsx, s.nsy,
                               s.nsz, ptr, idx, g.Lx, g.Ly, g.Lz, g.h, cfg.rho0, self.drive.g,
                               0.0, 0.0, self._dep_rows, self.vwx, self.vwy, self.vwz,
                               self.base, self.den, self.pair_w, self.fluid_share, self.vbx,
                               self.vby, self.vbz)

    def _fluid_pass(self) -> None:
        """The pair and fluid passes in one walk over each fluid row (the pair weights of
        this step into the fluid rows of ``pair_w``; wall rows: the walls'), then the
        density rate once every density gradient is known. ``vw`` holds the velocities the
        wall pass just set (fluid: their own)."""
        cfg, s, g = self.cfg, self.state, self.geom
        ptr, idx = self.nlist.ptr, self.nlist.idx
        # with no deposit yet, no pair has the pair viscosity: 1 skips the pass's search
        mu_dep = self.mu_dep if self._dep_rows.size else 1.0
        pair_fluid_pass_3d(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.rho, self.vol, s.kind, self.vwx,
                           self.vwy, self.vwz, ptr, idx, self.pair_w, g.Lx, g.Ly, g.Lz, g.h,
                           cfg.mu, self.drive.g, 0.0, 0.0, self.antuono, self.gradrho, s.ax,
                           s.ay, s.az, self.div, self.drho, self.grads, self.lren, self.status,
                           mu_dep, s.C, cfg.Dc, self.dC, self.conc, self.margin)
        density_rate_3d(s.x, s.y, s.z, s.rho, s.kind, ptr, idx, self.pair_w, g.Lx, g.Ly, g.Lz,
                        g.h, self.c, cfg.delta, self.antuono, self.gradrho, self.lren, self.div,
                        self.drho, self.margin)

    def _wall_pressure(self) -> None:
        s = self.state
        ptr, idx = self.nlist.ptr, self.nlist.idx
        P, Pt = s.P, self.Ptmp
        for _ in range(self.cfg.wall_iterations):
            wall_pressure_sweep(P, Pt, s.kind, ptr, idx, self.base, self.den, self.pair_w)
            P, Pt = Pt, P
        if P is not s.P:
            s.P[:] = P
        if self.fitted:
            cfg, g = self.cfg, self.geom
            wall_fit_pressure_3d(s.x, s.y, s.z, s.P, self.vol, s.kind, s.sd, s.nsx, s.nsy,
                                 s.nsz, self.kappa, ptr, idx, g.Lx, g.Ly, g.Lz, g.h, cfg.mu,
                                 cfg.rho0, self.drive.g, 0.0, 0.0, self.fit_coef, self.fit_n,
                                 FIT_COND_MIN, self.wall_rows, self.fit_pcoef)
            wall_fit_pressure_apply_3d(s.x, s.y, s.z, s.P, s.kind, s.sd, s.nsx, s.nsy, s.nsz,
                                       self.kappa, ptr, idx, g.Lx, g.Ly, g.Lz, g.h, self.fit_n,
                                       FIT_OWN_DEPTH * g.dx, self.wall_rows, self.fit_pcoef)

    def _pressure_pass(self) -> None:
        s, g = self.state, self.geom
        pressure_gradient_3d(s.x, s.y, s.z, s.rho, s.P, s.kind, self.nlist.ptr,
                             self.nlist.idx, self.pair_w, g.Lx, g.Ly, g.Lz, self.lren, s.ax,
                             s.ay, s.az, self.grads, self.margin)

    def _rates(self) -> None:
        """All accelerations at the current state (the start of a run)."""
        self._wall_pass()
        self._fluid_pass()
        self._wall_pressure()
        self._pressure_pass()

    def step(self) -> None:
        """One velocity Verlet step (module docstring), then the deposition rules."""
        cfg, s, g = self.cfg, self.state, self.geom
        dt = self.dt
        kick_drift_3d(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.kind, s.ax, s.ay, s.az, 0.5 * dt, dt,
                      g.Lx, g.Ly, g.Lz, s.C, self.injecting, self.drive.g, cfg.C_in)
        self.nlist.update(s.x, s.y, s.z)
        self._wall_pass()
        self._fluid_pass()
        drift_density_3d(s.rho, s.P, s.kind, self.drho, dt, cfg.rho0, self.c2)
        self._wall_pressure()
        self._pressure_pass()
        kick_3d(s.vx, s.vy, s.vz, s.kind, s.ax, s.ay, s.az, 0.5 * dt, s.C, self.dC, dt,
                self.conc)
        if cfg.shift_A > 0.0:
            umax = flow_moments_3d(s.vx, s.vy, s.vz, s.rho, s.mass, s.kind, cfg.rho0)[1]
            shift_3d(s.x, s.y, s.z, s.vx, s.vy, s.vz, s.rho, s.P, s.kind, self.grads,
                     cfg.shift_A, g.h, dt, umax, g.Lx, g.Ly, g.Lz, self.c2, cfg.rho0,
                     0.05 * g.h)
        if cfg.volume_correction:
            volume_correction(s.rho, s.P, s.kind, s.mass, cfg.rho0, self.c2)
        self.nlist.update(s.x, s.y, s.z)
        inject = self.injecting       # as 2-D: decided before the step count advances
        s.step += 1
        self.drive.update(self.superficial_velocity(), dt)
        if self.relax_steps and self.deposits_made:
            relax_new_deposits_3d(s.kind, s.vx, s.vy, s.vz, s.changed_at, s.step,
                                  self.relax_steps)
        if cfg.deposition and inject and s.step % cfg.deposition_every == 0:
            self._deposit()

    def _deposit(self) -> None:
        """The 2-D ``Solver._deposit``: re-entrainment (from the last wall pass), then the
        three-condition rule, enclosed fluid and (every ``SEAL_CHECK_EVERY`` applications)
        sealed pockets, each decided on the state before any conversion."""
        cfg, s, g = self.cfg, self.state, self.geom
        ptr, idx = self.nlist.ptr, self.nlist.idx
        changed = False
        if cfg.reentrainment and self._dep_rows.size:
            release_candidates_3d(s.kind, self.fluid_share, self.vbx, self.vby, self.vbz,
                                  cfg.release_exposure, cfg.v_release, s.changed_at, s.step,
                                  self.min_age_steps, self.flag)
            rel = np.flatnonzero(self.flag)
            if rel.size:
                s.kind[rel] = KIND_FLUID
                s.changed_at[rel] = s.step
                s.vx[rel] = self.vbx[rel]
                s.vy[rel] = self.vby[rel]
                s.vz[rel] = self.vbz[rel]
                s.rho[rel] = cfg.rho0 + s.P[rel] / self.c2   # as 2-D keeps solids' rho
                self.deposits_released += int(rel.size)
                changed = True
        capture = cfg.capture_factor * g.h
        nearest_solid_3d(s.x, s.y, s.z, s.kind, s.C, cfg.C_cr, ptr, idx, g.Lx, g.Ly, g.Lz,
                         capture, self.dmin)
        deposition_candidates_3d(s.kind, s.vx, s.vy, s.vz, s.C, self.dmin, cfg.C_cr, cfg.V_cr,
                                 capture, s.changed_at, s.step, self.recapture_steps,
                                 self.flag, self.p_capture)
        if self.deposits_made and cfg.enclosed_share > 0.0:
            enclosed_fluid_3d(s.x, s.y, s.z, self.vol, s.kind, ptr, idx, g.Lx, g.Ly, g.Lz, g.h,
                              cfg.enclosed_share, self.pocket)
            self.pocket &= ~self.flag
            self.deposits_enclosed += int(self.pocket.sum())
            self.flag |= self.pocket
        if (cfg.seal_pockets and s.step % (SEAL_CHECK_EVERY * cfg.deposition_every) == 0
                and (self.deposits_made or self.flag.any())):
            if sealed_pockets_3d(s.x, s.y, s.z, s.kind, ptr, idx, g.Lx, g.Ly, g.Lz,
                                 1.5 * g.dx, self.pocket):
                self.pocket &= ~self.flag
                self.deposits_sealed += int(self.pocket.sum())
                self.flag |= self.pocket
        new = np.flatnonzero(self.flag)
        if new.size:
            s.kind[new] = KIND_DEPOSIT
            s.changed_at[new] = s.step
            if not self.relax_steps:   # else the velocity ramps to zero (relax_new_deposits)
                s.vx[new] = 0.0
                s.vy[new] = 0.0
                s.vz[new] = 0.0
            fluid_normals_3d(s.x, s.y, s.z, self.vol, s.kind, ptr, idx, g.Lx, g.Ly, g.Lz, g.h,
                             s.nsx, s.nsy, s.nsz, self.flag)
            self.deposits_made += int(new.size)
            changed = True
        if changed:
            self.kinds_changed()

    def sample(self, g_applied: float | None = None) -> dict[str, float]:
        """The run's scalar diagnostics now (one row of the series): ``t`` (the injection
        time: ``time`` less the spin-up), ``K`` (with the force ``g_applied`` of the last
        step, by default the drive's), ``max_speed``, ``mach`` (``max_speed / c``),
        ``max_density_error``, ``fluid_mass``, ``U`` (the superficial velocity),
        ``deposits`` (the current count) and ``mean_C`` (the fluid's mean ``C / C_in``)."""
        cfg, s = self.cfg, self.state
        g = self.drive.g if g_applied is None else g_applied
        sx, smax, de, mf = flow_moments_3d(s.vx, s.vy, s.vz, s.rho, s.mass, s.kind, cfg.rho0)
        u = sx / self.geom.volume
        f = self._fluid
        mean_C = float(s.C[f].mean()) / cfg.C_in if f.any() else 0.0
        return {"t": self.injection_time, "K": u * cfg.mu / (cfg.rho0 * g), "max_speed": smax,
                "mach": smax / self.c, "max_density_error": de, "fluid_mass": mf, "U": u,
                "deposits": float(self._dep_rows.size), "mean_C": mean_C}

    def run(self, max_steps: int | None = None) -> Result3D:
        """Step through the spin-up and ``t_end`` (or ``max_steps``), sampling K every
        ``sample_every`` steps; with ``stop_when_steady`` stop once the steady criterion
        holds (K and the deposit count levelled off)."""
        cfg, s = self.cfg, self.state
        n_steps = self.spinup_steps + math.ceil(cfg.t_end / self.dt - 1e-9)
        if max_steps is not None:
            n_steps = min(n_steps, max_steps)
        crit = SteadyCriterion(tolerance=cfg.steady_tolerance, window=cfg.steady_window,
                               min_time=cfg.steady_min_time, with_deposits=cfg.deposition,
                               relaxation_time=self.drive.settling_time)
        ts: list[float] = []
        Ks: list[float] = []
        vmax: list[float] = []
        derr: list[float] = []
        mass: list[float] = []
        deps: list[int] = []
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
                deps.append(int(row["deposits"]))
                if not np.isfinite(Ks[-1]):
                    raise FloatingPointError(f"the run diverged at step {s.step}")
                if cfg.stop_when_steady and row["t"] >= 0.0:
                    tt = np.asarray(ts)
                    keep = tt >= 0.0
                    if crit.judge(tt[keep], np.asarray(Ks)[keep],
                                  np.asarray(deps, dtype=float)[keep]).levelled:
                        steady = True
                        break
        wall = time.perf_counter() - t0
        fallbacks = int(np.count_nonzero((self.status != 0) & self._fluid))
        return Result3D(t=np.asarray(ts), K=np.asarray(Ks), max_speed=np.asarray(vmax),
                        max_density_error=np.asarray(derr), fluid_mass=np.asarray(mass),
                        steps=s.step, steady=steady, wall_time=wall,
                        n_particles=self.geom.n_total, n_fluid=self.geom.n_fluid, dt=self.dt,
                        c=self.c, bhat_fallbacks=fallbacks,
                        deposits=np.asarray(deps, dtype=np.int64))
