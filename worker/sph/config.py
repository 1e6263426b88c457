"""Run configuration: the paper's Table 3 as defaults, with the repairs of ``spec/physics.md``.

Repairs: ``rho0 = 1e3`` kg/m3 (the paper prints 1e-3), ``dt = Cr dx / c`` (the paper prints the
inverse), and ``dt`` is the minimum of the acoustic, viscous (with the deposit viscosity when
deposition is on) and body-force limits. The viscous limit's coefficient is 0.04, not the
spec's 0.125 (which suits the classical SPH Laplacian): the consistent Laplacian (7, 8) with
the no-slip extrapolation is stiffer, and runs at the paper's geometry went unstable at
0.058 (S/dx = 60) and 0.096 (channel, 40 across) while 0.05 was stable at S/dx = 60 and 120;
``viscous_coefficient`` restores 0.125 if wanted. ``Dc`` defaults to the paper's "1e-7 mm2/s" read
literally (1e-13 m2/s); it is a user parameter and the Peclet number is reported.

All lengths are in m, times in s, SI units throughout. The flow is driven along +x by ``g``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

GEOMETRIES = ("array", "channel")
PAIR_VISCOSITIES = ("harmonic", "arithmetic")
INTEGRATORS = ("verlet", "midpoint")
DRIVES = ("force", "rate")
WALL_CONDITIONS = ("surface", "paper")
DENSITY_DIFFUSIONS = ("antuono", "molteni")


@dataclass
class SPHConfig:
    """Everything a run needs. Defaults reproduce the paper's Table 3 (repaired)."""

    # --- geometry -------------------------------------------------------------------------
    geometry: str = "array"          # "array": periodic square array of grains; "channel"
    D: float = 2.0e-4                # grain diameter (array)
    S: float = 2.5e-4                # grain centre spacing (array)
    nx: int = 4                      # cells along the flow (array)
    ny: int = 1                      # cells across the flow (array)
    channel_width: float = 1.0e-4    # fluid gap between the plates (channel)
    channel_length: float = 5.0e-5   # periodic length along the flow (channel)
    dx: float = 4.17e-6              # requested spacing; adjusted so the cell holds whole spacings
    h_factor: float = 2.5            # kernel support radius h = h_factor * dx
    wall_depth_factor: float = 1.0   # wall layers fill the grain to this many h below the surface
    # --- fluid ----------------------------------------------------------------------------
    rho0: float = 1.0e3
    mu: float = 1.0e-3
    Dc: float = 1.0e-13              # floc diffusivity, m2/s ("1e-7 mm2/s")
    g: float = 1.0e-2                # body-force acceleration along +x (drive "force")
    drive: str = "force"             # "force": constant g; "rate": constant Darcy velocity
    U: float | None = None           # target superficial (Darcy) velocity, m/s (drive "rate")
    Re: float | None = None          # or the target as Re = U D / nu (channel: U H / nu)
    drive_response_time: float | None = None  # controller time constant t_c (default: drive.py)
    g_max: float | None = None       # largest force the rate drive applies (default: dt's limit)
    c: float = 0.2                   # artificial sound speed
    Cr: float = 0.3                  # Courant number, dt_acoustic = Cr dx / c
    dt: float | None = None          # override the time step (must not exceed the limits)
    integrator: str = "midpoint"     # "midpoint" (2nd order, 2 passes) or "verlet" (1 pass)
    viscous_coefficient: float = 0.04  # dt_viscous = coef h^2 / nu_max (spec: 0.125, see below)
    delta: float = 0.1               # delta-SPH density diffusion coefficient (the filter)
    density_diffusion: str = "molteni"  # "antuono": with the gradient correction; "molteni"
    shift_A: float = 2.0             # particle shifting coefficient (0: off)
    volume_correction: bool = True   # keep the fluid volume sum m/rho at its fixed value
    # --- asphaltene -----------------------------------------------------------------------
    C_in: float = 1.0                # injected floc concentration (any unit; outputs use C/C_in)
    C_cr_ratio: float = 0.5          # C_cr = C_cr_ratio * C_in
    V_cr: float = 2.0e-4             # critical speed for deposition
    capture_factor: float = 1.0      # capture distance = capture_factor * h (<= 1)
    deposit_viscosity_factor: float = 10.0
    deposit_pair_viscosity: str = "harmonic"  # fluid-deposit pair: "harmonic" or "arithmetic" mean
    enclosed_share: float = 0.3      # fluid next to a deposit with less fluid kernel share joins it
    seal_pockets: bool = True        # fluid cut off from every flow path joins the deposit
    capture_time: float | None = None  # s: attachment at rate 1/capture_time (None: at once)
    capture_relax_time: float | None = None  # s over which a new deposit's velocity goes to 0
    deposition: bool = True
    deposition_every: int = 1        # apply the deposition rule every this many steps
    reentrainment: bool = False
    V_release: float | None = None   # deposit released when nearby fluid is faster (default 2 V_cr)
    release_exposure: float = 0.25   # minimum fluid share of a deposit's kernel sum to be released
    deposit_min_age: float | None = None  # s before a deposit may be released (default h/V_release)
    recapture_delay: float | None = None  # s before a released particle may deposit (default h/V_release)
    # --- run control ----------------------------------------------------------------------
    t_end: float = 1.0e-2            # simulated time after the spin-up (the ceiling in steady mode)
    stop_when_steady: bool = False   # stop once K (and the deposit count) levelled off (steady.py)
    steady_tolerance: float = 0.01   # largest spread (max - min) / mean over the trailing window
    steady_window: float = 0.25      # the trailing window, as a fraction of the run time so far
    steady_min_time: float = 0.0     # s: never stop before this injection time
    spinup_time: float = 0.0         # flow establishment before injection starts (no C, no deposits)
    inject: bool = True              # inflow concentration rule on
    series_every: int = 20           # steps between time-series samples
    snapshot_times: list[float] = field(default_factory=list)  # injection times (s) for snapshots
    checkpoint_every: int = 0        # steps between checkpoints (0: none)
    chunk_steps: int = 50            # steps between progress callbacks / cancellation checks
    threads: int = 1
    skin_factor: float = 0.1         # neighbour-list skin = skin_factor * h
    sort_every: int = 500            # steps between re-orderings of the particles by cell (0: never)
    wall_condition: str = "paper"    # "surface": no-slip on the grain surface (walls.py); "paper"
    fit_deposit_surfaces: bool = True  # wall_condition "surface": deposits get the fitted no-slip
    wall_extrapolation_cap: float = 3.0
    lattice_pair: bool = False       # step two lattices (offsets 1/8, 3/8 dx) and report K's mean
    wall_iterations: int = 3         # Jacobi sweeps of the wall pressure condition per stage

    # ------------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SPHConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown configuration keys: {unknown}")
        cfg = cls(**data)
        cfg.validate()
        return cfg

    @classmethod
    def from_file(cls, path: str | Path) -> SPHConfig:
        """Read a TOML or JSON file (a top-level ``[sph]`` table is accepted in TOML)."""
        path = Path(path)
        text = path.read_bytes()
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text.decode("utf-8"))
        if "sph" in data and isinstance(data["sph"], dict):
            data = data["sph"]
        return cls.from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def validate(self) -> None:
        if self.drive not in DRIVES:
            raise ValueError(f"drive must be one of {DRIVES}, got {self.drive!r}")
        if self.drive == "rate":
            if (self.U is None) == (self.Re is None):
                raise ValueError("drive 'rate' needs exactly one of U (m/s) and Re")
            given = "U" if self.U is not None else "Re"
            value = getattr(self, given)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{given} must be a finite number > 0, got {value!r}")
        if self.g_max is not None and not self.g_max > 0:
            raise ValueError("g_max must be > 0")
        if self.drive_response_time is not None and not self.drive_response_time > 0:
            raise ValueError("drive_response_time must be > 0")
        if not 0 <= self.enclosed_share < 0.5:
            raise ValueError("enclosed_share must be in [0, 0.5) (0: off)")
        if not 0 < self.steady_tolerance < 1:
            raise ValueError("steady_tolerance must be in (0, 1)")
        if not 0 < self.steady_window <= 0.5:
            raise ValueError("steady_window must be in (0, 0.5] (a fraction of the run so far)")
        if not self.steady_min_time >= 0:
            raise ValueError("steady_min_time must be >= 0")
        if self.capture_time is not None and not self.capture_time > 0:
            raise ValueError("capture_time must be > 0 (or unset: capture at once)")
        if self.capture_relax_time is not None and self.capture_relax_time < 0:
            raise ValueError("capture_relax_time must be >= 0")
        if self.geometry not in GEOMETRIES:
            raise ValueError(f"geometry must be one of {GEOMETRIES}, got {self.geometry!r}")
        if self.deposit_pair_viscosity not in PAIR_VISCOSITIES:
            raise ValueError(f"deposit_pair_viscosity must be one of {PAIR_VISCOSITIES}, "
                             f"got {self.deposit_pair_viscosity!r}")
        if self.wall_condition not in WALL_CONDITIONS:
            raise ValueError(f"wall_condition must be one of {WALL_CONDITIONS}, "
                             f"got {self.wall_condition!r}")
        if self.lattice_pair and not (self.geometry == "array"
                                      and self.wall_condition == "surface"
                                      and not self.deposition):
            raise ValueError("lattice_pair needs geometry 'array', wall_condition 'surface' "
                             "and deposition off (it averages the permeability of one "
                             f"geometry), got geometry {self.geometry!r}, wall_condition "
                             f"{self.wall_condition!r}, deposition {self.deposition}")
        if self.density_diffusion not in DENSITY_DIFFUSIONS:
            raise ValueError(f"density_diffusion must be one of {DENSITY_DIFFUSIONS}, "
                             f"got {self.density_diffusion!r}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        positive = ["dx", "h_factor", "rho0", "mu", "c", "Cr", "C_in", "wall_depth_factor"]
        if self.geometry == "array":
            positive += ["D", "S"]
            if not self.D < self.S:
                raise ValueError(f"need D < S (grains may not touch), got D={self.D}, S={self.S}")
            if self.nx < 1 or self.ny < 1:
                raise ValueError("nx and ny must be >= 1")
        else:
            positive += ["channel_width", "channel_length"]
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.Dc < 0:
            raise ValueError("Dc must be >= 0")
        if not 0 < self.capture_factor <= 1.0:
            raise ValueError("capture_factor must be in (0, 1] (the neighbour list reaches h)")
        if self.deposit_viscosity_factor <= 0 or self.wall_extrapolation_cap <= 0:
            raise ValueError("deposit_viscosity_factor and wall_extrapolation_cap must be > 0")
        if self.t_end < 0 or self.spinup_time < 0:
            raise ValueError("t_end and spinup_time must be >= 0")
        for name in ("series_every", "chunk_steps", "threads", "deposition_every"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1")
        if self.sort_every < 0:
            raise ValueError("sort_every must be >= 0")
        if self.checkpoint_every < 0 or self.wall_iterations < 1:
            raise ValueError("checkpoint_every must be >= 0, wall_iterations >= 1")
        if not 0 <= self.skin_factor <= 1:
            raise ValueError("skin_factor must be in [0, 1]")
        if not self.viscous_coefficient > 0:
            raise ValueError("viscous_coefficient must be > 0")
        if self.dt is not None and self.dt <= 0:
            raise ValueError("dt must be > 0")
        for name in ("deposit_min_age", "recapture_delay"):
            if getattr(self, name) is not None and getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0")
        if self.V_release is not None and self.V_release < self.V_cr:
            raise ValueError("V_release must be >= V_cr (release above the capture speed)")

    # ------------------------------------------------------------------ derived quantities
    @property
    def cell_length(self) -> float:
        """Length the lattice must tile exactly: S (array) or the channel's gap width."""
        return self.S if self.geometry == "array" else self.channel_width

    @property
    def dx_effective(self) -> float:
        """dx adjusted so that S (or the channel gap) holds a whole number of spacings."""
        n = max(1, round(self.cell_length / self.dx))
        return self.cell_length / n

    @property
    def h(self) -> float:
        return self.h_factor * self.dx_effective

    @property
    def nu(self) -> float:
        return self.mu / self.rho0

    @property
    def flow_length(self) -> float:
        """Length of the Reynolds and Peclet numbers: D (array) or the channel gap."""
        return self.D if self.geometry == "array" else self.channel_width

    @property
    def target_velocity(self) -> float | None:
        """The constant-rate drive's target superficial velocity (None for constant force)."""
        if self.drive != "rate":
            return None
        if self.U is not None:
            return self.U
        assert self.Re is not None  # validate(): drive "rate" has exactly one of U and Re
        return self.Re * self.nu / self.flow_length

    @property
    def deposit_pair_viscosity_ratio(self) -> float:
        """Viscosity of a fluid-deposit pair over mu.

        ``harmonic`` (default): ``2 k / (1 + k)``, the mean that keeps the shear stress
        continuous across a fluid/deposit interface (Cleary 1998; Morris 1997 for
        multi-viscosity SPH); it tends to 2 for a rigid deposit, so an immobile deposit does
        not set the time step. ``arithmetic``: ``(1 + k) / 2``, the earlier choice, 5.5 at
        ``k = 10``, which makes the viscous step 5.5 times smaller than the fluid needs.
        """
        return pair_viscosity_ratio(self.deposit_viscosity_factor, self.deposit_pair_viscosity)

    def time_step_limits(self) -> dict[str, float]:
        dx, h = self.dx_effective, self.h
        # deposits are immobile: the stiffest viscous coupling a fluid particle feels is the
        # fluid-deposit pair viscosity, not the deposit's own
        ratio = self.deposit_pair_viscosity_ratio if self.deposition else 1.0
        nu_max = self.nu * max(ratio, 1.0)
        limits = {
            "acoustic": self.Cr * dx / self.c,
            "viscous": self.viscous_coefficient * h * h / nu_max,
        }
        if self.drive == "force":
            # (constant rate: the controller keeps g below the limit of the step instead)
            limits["body_force"] = 0.25 * math.sqrt(h / abs(self.g)) if self.g != 0 else math.inf
        if self.Dc > 0:
            limits["diffusion"] = 0.125 * h * h / self.Dc
        return limits

    def matched_sound_speed(self) -> float:
        """The sound speed at which the acoustic step ``Cr dx / c`` equals the viscous one.

        The largest ``c`` that costs no steps where the viscous limit sets the step (Stokes
        flow at fine resolution): it puts the acoustic modes as far above the flow's own time
        scale as the step allows, so a start-up flow's K approaches its limit without an
        acoustic ripple (docs/sph-validation.md, "Steady mode")."""
        return self.Cr * self.dx_effective / self.time_step_limits()["viscous"]

    def time_step(self) -> float:
        limit = min(self.time_step_limits().values())
        if self.dt is not None:
            if self.dt > limit * (1 + 1e-12):
                raise ValueError(f"dt={self.dt} exceeds the stability limit {limit}")
            return self.dt
        return limit

    def step_counts(self, dt: float | None = None) -> tuple[int, int]:
        """``(spin-up steps, all steps)`` of a run stepping at ``dt`` (default
        :meth:`time_step`): the spin-up, then ``t_end`` of injection, each rounded up."""
        dt = self.time_step() if dt is None else dt
        spinup = math.ceil(self.spinup_time / dt - 1e-9)
        return spinup, spinup + math.ceil(self.t_end / dt - 1e-9)

    @property
    def C_cr(self) -> float:
        return self.C_cr_ratio * self.C_in

    def capture_relax_steps(self, dt: float) -> int:
        """Steps over which a new deposit's velocity is ramped to zero (default 10 h / c).

        Stopping a captured particle at once launches a pressure wave (an impulse of
        ``rho c |v|``); ramping its velocity, as the fluid sees it, over several acoustic
        times ``h / c`` imposes the no-slip condition of the new solid quasi-statically.
        """
        return capture_relax_step_count(self.capture_relax_time, self.h, self.c, dt)

    @property
    def v_release(self) -> float:
        return self.V_release if self.V_release is not None else 2.0 * self.V_cr

    def hysteresis_steps(self, dt: float) -> tuple[int, int]:
        """``(deposit_min_age, recapture_delay)`` in steps of ``dt`` (defaults h / V_release)."""
        return hysteresis_step_counts(self.deposit_min_age, self.recapture_delay, self.h,
                                      self.v_release, dt)


def pair_viscosity_ratio(k: float, mean: str) -> float:
    """A fluid-deposit pair's viscosity over ``mu`` for the deposit viscosity factor ``k``:
    the ``"harmonic"`` ``2 k / (1 + k)`` or the ``"arithmetic"`` ``(1 + k) / 2`` mean
    (:attr:`SPHConfig.deposit_pair_viscosity_ratio`; shared with the 3-D config)."""
    if mean == "arithmetic":
        return 0.5 * (1.0 + k)
    return 2.0 * k / (1.0 + k)


def capture_relax_step_count(relax_time: float | None, h: float, c: float, dt: float) -> int:
    """:meth:`SPHConfig.capture_relax_steps` from its parts (default time ``10 h / c``)."""
    t = 10.0 * h / c if relax_time is None else relax_time
    return max(0, math.ceil(t / dt - 1e-9))


def hysteresis_step_counts(min_age: float | None, delay: float | None, h: float,
                           v_release: float, dt: float) -> tuple[int, int]:
    """:meth:`SPHConfig.hysteresis_steps` from its parts (defaults ``h / V_release``)."""
    default = h / v_release if v_release > 0 else 0.0
    out = []
    for v in (min_age, delay):
        t = default if v is None else v
        out.append(math.ceil(t / dt - 1e-9) if t > 0 else 0)
    return out[0], out[1]


def toml_value(value: Any) -> str:
    """One value in TOML syntax (numbers, booleans, strings and lists of them)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")


def config_toml(parameters: dict[str, Any], header: list[str] | None = None) -> str:
    """Parameters as the ``[sph]`` TOML file the CLI reads (``None`` values: left out, the
    solver's default applies). ``SPHConfig.from_file`` reads it back to the same config."""
    lines = [f"# {line}" for line in header or []]
    lines.append("[sph]")
    names = [f.name for f in dataclasses.fields(SPHConfig)]
    for name in names:
        if name in parameters and parameters[name] is not None:
            lines.append(f"{name} = {toml_value(parameters[name])}")
    return "\n".join(lines) + "\n"


def gebart_square(D: float, S: float) -> float:
    """Gebart (1992) closed form for the square array, K in m2 (runs ~9 % high at c = 0.5)."""
    a = D / 2
    c = math.pi * D * D / (4 * S * S)
    return a * a * 16 / (9 * math.pi * math.sqrt(2)) * (math.sqrt(math.pi / (4 * c)) - 1) ** 2.5


def estimated_permeability(cfg: SPHConfig) -> float:
    """A priori K (m2): Gebart for the array, H^2 / 12 for the channel gap."""
    if cfg.geometry == "array":
        return gebart_square(cfg.D, cfg.S)
    return cfg.channel_width ** 2 / 12.0


def dimensionless_groups(cfg: SPHConfig, U: float | None = None) -> dict[str, float]:
    """The groups the physics depends on (spec "similarity"), with U the Darcy velocity.

    ``Re = U D / nu``, ``Pe = U D / Dc``, ``Ma = U / c``, ``V_cr / U``, ``C_cr / C_in``,
    capture distance / h, deposit viscosity ratio, ``D / S`` and the resolution ``S / dx``.
    Without a measured U: the constant-rate target, or the estimate ``U = K g / nu`` with
    Gebart's permeability (channel: the plane Poiseuille mean).
    """
    length = cfg.flow_length
    if U is None:
        if cfg.target_velocity is not None:
            U = cfg.target_velocity
        else:
            U = estimated_permeability(cfg) * cfg.g / cfg.nu
    U = abs(U)
    groups = {
        "U": U,
        "Re": U * length / cfg.nu,
        "Pe": U * length / cfg.Dc if cfg.Dc > 0 else math.inf,
        "Ma": U / cfg.c,
        "V_cr_over_U": cfg.V_cr / U if U > 0 else math.inf,
        "C_cr_ratio": cfg.C_cr_ratio,
        "capture_over_h": cfg.capture_factor,
        "deposit_viscosity_ratio": cfg.deposit_viscosity_factor,
        "cell_Reynolds": cfg.c * cfg.dx_effective / cfg.nu,
    }
    if cfg.geometry == "array":
        groups["D_over_S"] = cfg.D / cfg.S
        groups["S_over_dx"] = cfg.S / cfg.dx_effective
        groups["time_scale_s"] = cfg.S / U if U > 0 else math.inf
    return groups


#: Narrowest throat, in particle spacings, below which a run is warned that K is not resolved:
#: with the fitted walls and the staggered lattice (geometry.lattice_offset) every fraction
#: to 0.65 is within 0.5 % at S/dx = 60 (throats of 5.4 spacings and wider); throats of
#: 2.7-4.5 spacings (S/dx = 30-50) were measured 0.4-1.9 % off.
THROAT_SPACINGS_MIN = 5.0


def warnings_for(groups: dict[str, float], max_density_error: float | None = None,
                 max_mach: float | None = None) -> list[str]:
    """The spec's warnings: weak compressibility fails for Ma > 0.1 or density error > 1 %."""
    out = []
    ma = max_mach if max_mach is not None else groups["Ma"]
    if ma > 0.1:
        out.append(f"Mach number {ma:.3g} > 0.1: weakly compressible assumption fails; raise c")
    if max_density_error is not None and max_density_error > 0.01:
        out.append(f"density variation {max_density_error:.3g} > 1 %: raise c")
    if groups["Re"] > 1.0:
        out.append(f"Reynolds number {groups['Re']:.3g} > 1: not Stokes flow")
    if groups["cell_Reynolds"] > 10:
        out.append(f"cell Reynolds number c dx / nu = {groups['cell_Reynolds']:.3g} > 10: "
                   "acoustic modes weakly damped, the filter carries stability")
    if "S_over_dx" in groups:
        throat = groups["S_over_dx"] * (1.0 - groups["D_over_S"])
        if throat < THROAT_SPACINGS_MIN:
            out.append(f"the throats are {throat:.3g} spacings wide (< {THROAT_SPACINGS_MIN:g}):"
                       " there the grain walls' K error reaches 2 % and depends on how the "
                       "lattice falls across the throat (docs/sph-validation.md); refine dx")
    return out
