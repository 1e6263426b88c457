"""Runs specified by their dimensionless groups (spec "Driving: constant flow rate, and similarity").

The physics of a deposition run depends only on ``Re = U D / nu``, ``Pe = U D / Dc``,
``V_cr / U``, ``C_cr / C_in``, capture distance / ``h``, the deposit viscosity ratio and the
geometry ``D / S`` (with the resolution ``S / dx``); a run at another ``U`` with the same groups
is the same run with every time scaled by ``S / U``. :class:`SimilaritySpec` holds those groups
and the run length in units of ``S / U``; :meth:`SimilaritySpec.to_config` chooses the
dimensional values:

* ``S``, ``mu``, ``rho0`` as given (the paper's by default), ``D = (D / S) S``,
  ``dx = S / (S / dx)``;
* ``U = Re nu / D``, held by the constant-rate drive; ``Dc = U D / Pe``; ``V_cr = (V_cr / U) U``;
* the sound speed from the state the run ends in, not from ``U``: a deposit layer grows until
  the fluid next to it moves at ``V_cr``, i.e. to a channel width ``w_f = sqrt(6 U S dx /
  V_cr)`` (:meth:`SimilaritySpec.final_gap`), where the peak speed is ``1.5 U S / w_f`` and
  the force holding ``U`` is ``nu U / K_f``; ``c`` is the larger of ``u_peak / Ma_max`` and
  the speed that keeps the density variation of that force's drop over the row of cells
  below ``density_variation_max`` (:meth:`SimilaritySpec.sound_speed`); the drive may apply
  up to 1.5 times that force, so below ``K_f / 1.5`` the rate is no longer held and the run
  says so (its tracking error).

The acoustic step is taken at ``Cr = 0.5`` (:data:`COURANT`; the solver's default 0.3 is kept
for dimensional runs). Chosen by A/B runs of the coarse Figure 7 (S/dx = 30, two cells, steady
mode; two replicates per Courant number whose capture draws differ, 2026-12-18): at 0.4 and
0.399, K/K_init at the end 0.282 and 0.251, fit K_fin/K_init 0.287 and 0.265, tau 2.24 and
2.00 S/U; at 0.5 and 0.499, 0.294 and 0.246, 0.306 and 0.261, 2.17 and 1.94: the change is
well inside the replicate spread (0.03 in K/K_init), the density variation stays under 0.8 %,
and 0.5 takes a fifth fewer steps than 0.4 (a quarter fewer than 0.3 did). Earlier, 0.4
against 0.3 was the same kind of A/B. (A lower sound speed is not free in the same way:
``density_variation_max`` 0.045 with Cr 0.4 gave tau 1.81 S/U.)

Nothing else is free: with ``S / dx`` and ``Ma`` fixed the step in units of ``S / U`` is
``Cr (dx / S) (U / c)`` (acoustic) or ``0.04 h^2 U / (S nu k)`` (viscous, ``k`` the pair
viscosity ratio), independent of the dimensional scale; :meth:`SimilaritySpec.report` gives
them and the limiting one. Times (``t_end``, spin-up, snapshots) are given as ``t U / S``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from worker.sph.config import SPHConfig, gebart_square

#: Courant number of the acoustic step of runs by groups (module docstring: why not 0.3).
COURANT = 0.5

#: Keys of :class:`SPHConfig` that a similarity specification may also set directly
#: (run control and numerics that do not change the physical groups).
PASS_THROUGH = ("nx", "ny", "h_factor", "Cr", "integrator", "delta", "shift_A", "threads",
                "series_every", "checkpoint_every", "chunk_steps", "sort_every",
                "deposition", "reentrainment", "inject", "wall_iterations",
                "drive_response_time", "capture_relax_time", "viscous_coefficient",
                "deposition_every", "stop_when_steady", "steady_tolerance", "steady_window",
                "wall_extrapolation_cap", "wall_condition", "density_diffusion",
                "fit_deposit_surfaces", "lattice_pair")


def spec_from_mapping(cls: Any, data: dict[str, Any], pass_through: tuple[str, ...],
                      what: str) -> Any:
    """A validated spec dataclass ``cls`` (its groups, and ``pass_through`` solver keys in its
    ``extra``) from a mapping; unknown keys are an error that lists the accepted ones."""
    names = {f.name for f in dataclasses.fields(cls)} - {"extra"}
    unknown = sorted(set(data) - names - set(pass_through))
    if unknown:
        raise ValueError(f"unknown {what} keys: {unknown} (groups: {sorted(names)}, "
                         f"also accepted: {list(pass_through)})")
    spec = cls(**{k: v for k, v in data.items() if k in names},
               extra={k: v for k, v in data.items() if k in pass_through})
    spec.validate()
    return spec


def spec_to_mapping(spec: Any) -> dict[str, Any]:
    """A spec's groups and its ``extra`` keys in one mapping (what ``spec_from_mapping`` reads)."""
    data = dataclasses.asdict(spec)
    extra = data.pop("extra")
    return {**data, **extra}


@dataclass
class SimilaritySpec:
    """A deposition run by its dimensionless groups; defaults: the paper's Figure 7 case."""

    Re: float = 0.2                   # U D / nu (U the superficial velocity)
    Pe: float = 200.0                 # U D / Dc
    V_cr_over_U: float = 20.0         # critical speed of capture over U
    C_cr_ratio: float = 0.5           # C_cr / C_in
    capture_over_h: float = 1.0       # capture distance / h
    deposit_viscosity_ratio: float = 10.0
    D_over_S: float = 0.8             # grain diameter over spacing (paper: 200 / 250 um)
    S_over_dx: float = 60.0           # resolution (paper: 60)
    V_release_over_V_cr: float = 2.0  # re-entrainment speed over V_cr
    capture_time: float = 0.5         # attachment time, in S / U
    Ma_max: float = 0.1               # Mach number at the fastest throat speed
    density_variation_max: float = 0.03   # target max |rho / rho0 - 1| at the final force
    K_ratio_floor: float = 0.1        # the rate is held down to this K/K_init (sets c, g_max)
    t_end: float = 20.0               # run length after injection starts, in S / U
    spinup: float = 0.05              # flow establishment before injection, in S / U
    snapshot_times: list[float] = field(default_factory=list)   # in S / U
    S: float = 2.5e-4                 # m (paper)
    mu: float = 1.0e-3                # Pa s (paper)
    rho0: float = 1.0e3               # kg/m3 (repaired)
    extra: dict[str, Any] = field(default_factory=dict)   # PASS_THROUGH keys

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SimilaritySpec:
        return spec_from_mapping(cls, data, PASS_THROUGH, "similarity")

    def to_dict(self) -> dict[str, Any]:
        return spec_to_mapping(self)

    def validate(self) -> None:
        for name in ("Re", "Pe", "V_cr_over_U", "S_over_dx", "Ma_max", "S", "mu", "rho0",
                     "capture_time", "K_ratio_floor",
                     "density_variation_max",
                     "deposit_viscosity_ratio", "V_release_over_V_cr"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if not 0 < self.D_over_S < 1:
            raise ValueError(f"D_over_S must be in (0, 1) (grains may not touch), got {self.D_over_S}")
        if not 0 < self.capture_over_h <= 1:
            raise ValueError(f"capture_over_h must be in (0, 1], got {self.capture_over_h}")
        if not 0 <= self.C_cr_ratio:
            raise ValueError(f"C_cr_ratio must be >= 0, got {self.C_cr_ratio}")
        if self.V_release_over_V_cr < 1:
            raise ValueError("V_release_over_V_cr must be >= 1 (release above the capture speed)")
        if not self.Ma_max <= 0.3:
            raise ValueError(f"Ma_max must be <= 0.3 (weak compressibility), got {self.Ma_max}")
        if self.t_end < 0 or self.spinup < 0:
            raise ValueError("t_end and spinup (in S / U) must be >= 0")

    # ------------------------------------------------------------------ dimensional values
    @property
    def nu(self) -> float:
        return self.mu / self.rho0

    @property
    def D(self) -> float:
        return self.D_over_S * self.S

    @property
    def U(self) -> float:
        return self.Re * self.nu / self.D

    @property
    def time_scale(self) -> float:
        """``S / U`` in seconds: the unit of the dimensionless times."""
        return self.S / self.U

    def final_gap_ratio(self) -> float:
        """Estimated final over clean throat gap, ``w_f / w0`` (at most 1)."""
        return self.final_gap() / (self.S - self.D)

    def final_gap(self) -> float:
        """The channel width at which the deposit stops growing, ``w_f``.

        A deposit grows while the fluid particles next to it are slower than ``V_cr``. They
        sit about one spacing ``dx`` from the deposit's particles, where the velocity is
        zero, so in a channel of width ``w`` carrying ``Q = U S`` per unit depth (wall shear
        ``6 Q / w^2``) growth stops at ``6 Q dx / w^2 = V_cr``: ``w_f = sqrt(6 U S dx / V_cr)``,
        at most the clean throat ``S - D``. (The spec's estimate puts the capture distance
        ``h`` where ``dx`` is; runs follow ``dx``: the near-wall particle is the one that is
        captured. The rule is resolution dependent, which is why ``S_over_dx`` is a group.)
        """
        dx = self.S / self.S_over_dx
        w_f = math.sqrt(6.0 * self.S * dx / self.V_cr_over_U)
        return min(w_f, self.S - self.D)

    def final_permeability(self) -> float:
        """``K_f`` the sound speed and the force bound are sized for: the smaller of the
        channels narrowed to ``w_f`` all along the cell (``w_f^3 / 12`` per cell height
        ``S``) and ``K_ratio_floor`` times the clean permeability. Runs at S/dx = 40 fell to
        half the channel estimate, and went unstable once the density variation of the
        force passed 5 %: the floor keeps the estimate on the safe side."""
        K0 = gebart_square(self.D, self.S)
        return min(K0, self.final_gap() ** 3 / (12.0 * self.S), self.K_ratio_floor * K0)

    def final_force(self) -> float:
        """The body force that holds ``U`` through the final deposit, ``nu U / K_f``."""
        return self.nu * self.U / self.final_permeability()

    @property
    def cells_along_flow(self) -> int:
        """Grain cells in the row along the flow (``nx``; the paper's four by default)."""
        return int(self.extra.get("nx", 4))

    def sound_speed(self) -> float:
        """``c`` from the larger of the Mach and the density-variation limits.

        Mach: ``c = u_peak / Ma_max``. Density: in Stokes flow the modified pressure varies
        by the force's drop ``rho g L`` over the periodic length along the flow,
        ``L = nx S``. On the clean array the drop is shared evenly by the cells (``a rho g S``
        per cell, ``a`` = 0.37: 2.6 % measured at ``g S / c^2 = 0.071``), but deposits never
        narrow the throats of a row evenly, and the most closed throat takes most of the
        drop: runs sized on one cell's drop went unstable once the cells' mean densities
        spread by 15-40 % (S/dx = 30 and 40, four cells; fluid in the dead zones between
        grains down to 0.6 rho0, at Mach 0.03). So
        ``c^2 = g_f L / density_variation_max`` with ``g_f`` :meth:`final_force`. At low Re
        the density limit is the larger one.
        """
        length = self.cells_along_flow * self.S
        c_density = math.sqrt(self.final_force() * length / self.density_variation_max)
        return max(self.peak_speed() / self.Ma_max, c_density)

    def peak_speed(self) -> float:
        """The fastest throat speed expected: ``1.5 Q / w_f``."""
        return 1.5 * self.U * self.S / self.final_gap()

    def to_config(self) -> SPHConfig:
        U, ts = self.U, self.time_scale
        data: dict[str, Any] = {
            "geometry": "array", "D": self.D, "S": self.S, "nx": self.cells_along_flow, "ny": 1,
            "dx": self.S / self.S_over_dx, "rho0": self.rho0, "mu": self.mu,
            "Dc": U * self.D / self.Pe, "drive": "rate", "Re": self.Re,
            "g": self.nu * U / gebart_square(self.D, self.S),
            "c": self.sound_speed(), "Cr": COURANT,
            "g_max": 1.5 * self.final_force(),
            "V_cr": self.V_cr_over_U * U, "C_cr_ratio": self.C_cr_ratio,
            "capture_factor": self.capture_over_h,
            "deposit_viscosity_factor": self.deposit_viscosity_ratio,
            "V_release": self.V_release_over_V_cr * self.V_cr_over_U * U,
            "capture_time": self.capture_time * ts,
            "deposition": True, "reentrainment": True, "integrator": "verlet",
            "t_end": self.t_end * ts, "spinup_time": self.spinup * ts,
            "snapshot_times": [float(t) * ts for t in self.snapshot_times],
        }
        data.update(self.extra)
        return SPHConfig.from_dict(data)

    def report(self) -> dict[str, Any]:
        """The chosen dimensional values and the cost per unit of ``t U / S``."""
        cfg = self.to_config()
        limits = cfg.time_step_limits()
        dt = cfg.time_step()
        return {
            "U": self.U, "time_scale_s": self.time_scale, "c": cfg.c, "Dc": cfg.Dc,
            "V_cr": cfg.V_cr, "peak_speed_estimate": self.peak_speed(),
            "final_gap_ratio_estimate": self.final_gap_ratio(),
            "K_ratio_estimate": self.final_permeability() / gebart_square(self.D, self.S),
            "Ma_at_U": self.U / cfg.c, "dt": dt,
            "limiting_step": min(limits, key=limits.__getitem__),
            "steps_per_time_unit": self.time_scale / dt,
        }


def config_from_file(path: str | Path) -> SPHConfig:
    """A TOML/JSON run file: an ``[sph]`` table of solver fields, or a ``[similarity]`` table
    of groups (with optional ``[sph]`` overrides beside it)."""
    path = Path(path)
    text = path.read_bytes()
    data = json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text.decode("utf-8"))
    return config_from_mapping(data)


def config_from_mapping(data: dict[str, Any]) -> SPHConfig:
    """An :class:`SPHConfig` from a mapping with either SPHConfig fields or a ``similarity``
    table (groups, with optional SPHConfig overrides beside it in ``sph``)."""
    if "similarity" in data:
        spec = SimilaritySpec.from_dict(dict(data["similarity"]))
        cfg = spec.to_config()
        overrides = dict(data.get("sph", {}))
        if overrides:
            cfg = SPHConfig.from_dict({**cfg.to_dict(), **overrides})
        return cfg
    inner = data.get("sph", data)
    return SPHConfig.from_dict(inner if isinstance(inner, dict) else data)
