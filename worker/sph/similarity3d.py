"""3-D deposition runs specified by their dimensionless groups (the 2-D
:mod:`worker.sph.similarity` for sphere packs; spec "Driving: constant flow rate, and
similarity").

The physics of a 3-D deposition run depends only on ``Re = U d / nu`` and ``Pe = U d / Dc``
(``d`` the bead diameter, ``U`` the superficial velocity), ``V_cr / U``, ``C_cr / C_in``,
capture distance / ``h``, the deposit viscosity ratio, the pack (lattice and solid fraction,
or beads, size ratio, porosity and seed) and the resolution ``L / dx`` (``spacings``); a run
at another scale with the same groups is the same run with every time scaled by ``L / U``
(``L`` the cube side: the time unit of 3-D deposition fits). :class:`SimilaritySpec3D` holds
the groups and the run length in units of ``L / U``; :meth:`SimilaritySpec3D.parameters`
chooses the dimensional values:

* ``d``, ``mu``, ``rho0`` as given (the tube's 160 um beads and the paper's fluid by default);
  a cubic array's cell side from ``d`` and the solid fraction, a random pack's radii
  ``d / 2`` on average with ``r_min / r_max = size_ratio`` (its cell side is the pack's);
* ``U = Re nu / d``, held by the constant-rate drive (first guess of the force: ``nu U / K0``
  with ``K0`` the sizing rule's estimate,
  :meth:`~worker.sph.sphere_packs.SpherePack.estimated_permeability`); ``Dc = U d / Pe``;
  ``V_cr = (V_cr / U) U``; the release speed and times likewise;
* the sound speed from the state the run is sized to reach, as in 2-D: the rate is held down
  to ``K_f = K_ratio_floor K0``, where the force is ``g_f = nu U / K_f`` and its pressure drop
  over the cell, ``rho g_f L``, must vary the density by at most ``density_variation_max``;
  and the fastest pore speed there, ``PEAK_OVER_INTERSTITIAL (U / phi) / sqrt(K_ratio_floor)``
  (a pore narrowed at fixed flux: speed ~ 1 / area ~ K^(-1/2)), must stay below
  ``Ma_max c``. ``c`` is the larger of the two.

The spin-up defaults to 0.25 ``L / U``: the rate drive starts from the force the estimate ``K0``
gives, and where the coarse cell's own K is higher (7 % at 10 spacings a side on simple cubic)
the flow overshoots ``U`` (by 8.8 % there) and settles over 0.1-0.2 ``L / U``.

Steady mode (``stop_when_steady``) never stops before ``steady_after`` (2 ``L / U`` by default):
deposits form in bursts as the injected fluid reaches the slow fluid by the grains, and
between bursts K and the deposit count can be flat for a quarter of the run so far (12
spacings a side: from 0.13 to 0.44 ``L / U`` and from 0.75 to 1.06, then K fell from 0.83
to 0.47 of K_init by 2 ``L / U``; with ``steady_after = 1`` that run stopped at 1.0 with K at
0.80). The window is a quarter of the run so far, so from 2 ``L / U`` on it spans at least
half an ``L / U``, longer than the lulls seen.

The acoustic step keeps the 3-D solver's Courant number (0.3: 2-D's 0.5 for runs by groups was
chosen by A/B runs in 2-D only). :meth:`SimilaritySpec3D.report` gives the step in units of
``L / U`` and which limit sets it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

from worker.sph.geometry3d import cube_spacing
from worker.sph.similarity import spec_from_mapping, spec_to_mapping
from worker.sph.solver3d import Config3D, requested_spacing, time_step_limits
from worker.sph.sphere_array_drag import SPHERES_PER_CUBE
from worker.sph.sphere_packs import LATTICES, TOUCHING, SpherePack, cubic_array, random_pack

#: Geometries a 3-D run by groups may have (a deposition run needs grains: no channel).
GEOMETRIES = ("sc", "bcc", "fcc", "random")

#: Fastest pore speed over the mean interstitial speed ``U / phi`` the sound speed is sized
#: for; measured on a clean simple-cubic cell at c = 0.125 (12-20 spacings): 1.9. The
#: margin covers denser packs.
PEAK_OVER_INTERSTITIAL = 3.0

#: Config3D fields a spec may also set (numerics and run control that do not change the
#: groups).
PASS_THROUGH_3D = ("h_factor", "Cr", "delta", "density_diffusion", "shift_A", "wall_iterations",
                   "wall_extrapolation_cap", "crevice_share", "viscous_coefficient",
                   "drive_response_time", "capture_relax_time", "deposition_every",
                   "reentrainment", "inject", "sample_every", "stop_when_steady",
                   "steady_tolerance", "steady_window", "enclosed_share", "seal_pockets",
                   "deposit_pair_viscosity", "release_exposure")


@dataclass
class SimilaritySpec3D:
    """A 3-D deposition run by its dimensionless groups; times in units of ``L / U``."""

    geometry: str = "sc"              # "sc", "bcc", "fcc" (one unit cell) or "random"
    solid_fraction: float = 0.125     # cubic arrays
    n_beads: int = 8                  # random pack
    size_ratio: float = 150.0 / 170.0  # r_min / r_max of a random pack (the tube's beads)
    porosity: float = 0.4             # random pack
    seed: int = 1                     # random pack
    spacings: int = 16                # resolution: particle spacings per cube side
    Re: float = 0.2                   # U d / nu (U the superficial velocity)
    Pe: float = 200.0                 # U d / Dc
    V_cr_over_U: float = 0.5          # critical speed of capture over U
    C_cr_ratio: float = 0.5           # C_cr / C_in
    capture_over_h: float = 1.0       # capture distance / h
    deposit_viscosity_ratio: float = 10.0
    V_release_over_V_cr: float = 2.0  # re-entrainment speed over V_cr
    capture_time: float = 0.0         # attachment time in L / U (0: at once)
    Ma_max: float = 0.1               # Mach number at the fastest pore speed expected
    density_variation_max: float = 0.03   # max |rho / rho0 - 1| at the final force
    K_ratio_floor: float = 0.1        # the rate is held down to this K / K_init (sizes c)
    t_end: float = 4.0                # injection time, in L / U
    spinup: float = 0.25              # flow establishment before injection, in L / U
    steady_after: float = 2.0         # steady mode never stops before this, in L / U
    snapshot_times: list[float] = field(default_factory=list)   # in L / U
    d: float = 1.6e-4                 # bead diameter, m (sets the scale only)
    mu: float = 1.0e-3                # Pa s (sets the scale only)
    rho0: float = 1.0e3               # kg/m3 (sets the scale only)
    extra: dict[str, Any] = field(default_factory=dict)   # PASS_THROUGH_3D keys

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SimilaritySpec3D:
        """The spec of a mapping (a ``[similarity3d]`` table); unknown keys are an error that
        lists the accepted ones."""
        spec: SimilaritySpec3D = spec_from_mapping(cls, data, PASS_THROUGH_3D, "3-D similarity")
        return spec

    def to_dict(self) -> dict[str, Any]:
        return spec_to_mapping(self)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first invalid group."""
        if self.geometry not in GEOMETRIES:
            raise ValueError(f"geometry must be one of {GEOMETRIES} (a run by groups "
                             f"deposits on grains), got {self.geometry!r}")
        for name in ("Re", "Pe", "V_cr_over_U", "Ma_max", "density_variation_max",
                     "K_ratio_floor", "deposit_viscosity_ratio", "d", "mu", "rho0"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if not self.d ** 3 > 0.0:
            raise ValueError(f"d: a bead diameter of {self.d:g} m is outside floating point "
                             "(its cube underflows)")
        if self.geometry in LATTICES and not 0 < self.solid_fraction < TOUCHING[self.geometry]:
            raise ValueError(f"solid_fraction must be in (0, {TOUCHING[self.geometry]:.4f}) "
                             f"for {self.geometry} (its spheres touch there), got "
                             f"{self.solid_fraction}")
        if not 0 < self.size_ratio <= 1:
            raise ValueError(f"size_ratio (r_min / r_max) must be in (0, 1], got {self.size_ratio}")
        if not 0 < self.capture_over_h <= 1:
            raise ValueError(f"capture_over_h must be in (0, 1], got {self.capture_over_h}")
        if not 0 <= self.C_cr_ratio:
            raise ValueError(f"C_cr_ratio must be >= 0, got {self.C_cr_ratio}")
        if self.V_release_over_V_cr < 1:
            raise ValueError("V_release_over_V_cr must be >= 1 (release above the capture "
                             f"speed), got {self.V_release_over_V_cr}")
        if not self.Ma_max <= 0.3:
            raise ValueError(f"Ma_max must be <= 0.3 (weak compressibility), got {self.Ma_max}")
        if not self.K_ratio_floor <= 1:
            raise ValueError(f"K_ratio_floor must be <= 1, got {self.K_ratio_floor}")
        for name in ("t_end", "spinup", "capture_time", "steady_after"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} (in L / U) must be >= 0, got {getattr(self, name)}")
        if self.spacings < 4:
            raise ValueError(f"spacings must be >= 4, got {self.spacings}")

    # ------------------------------------------------------------------ dimensional values
    @property
    def nu(self) -> float:
        return self.mu / self.rho0

    @property
    def U(self) -> float:
        """The superficial velocity, ``Re nu / d``."""
        return self.Re * self.nu / self.d

    @property
    def radii(self) -> tuple[float, float]:
        """``(r_min, r_max)``: equal spheres of diameter ``d`` for an array; for a random
        pack, mean ``d / 2`` with ``r_min / r_max = size_ratio``."""
        if self.geometry in LATTICES:
            return 0.5 * self.d, 0.5 * self.d
        r_max = self.d / (1.0 + self.size_ratio)
        return self.size_ratio * r_max, r_max

    @cached_property
    def pack(self) -> SpherePack:
        """The pack these groups describe, at the scale ``d`` (built once: a spec is not
        changed after it is made)."""
        if self.geometry in LATTICES:
            a = 0.5 * self.d
            n = SPHERES_PER_CUBE[self.geometry]
            L = a * (4.0 * math.pi * n / (3.0 * self.solid_fraction)) ** (1.0 / 3.0)
            return cubic_array(self.geometry, self.solid_fraction, L)
        r_min, r_max = self.radii
        return random_pack(self.n_beads, r_min, r_max, self.porosity, self.seed)

    @property
    def time_scale(self) -> float:
        """``L / U`` in seconds: the unit of the dimensionless times."""
        return self.pack.L / self.U

    @cached_property
    def clean_permeability(self) -> float:
        """``K0``, the sizing rule's estimate for the clean pack (m2)."""
        return self.pack.estimated_permeability()

    def final_force(self) -> float:
        """The force that holds ``U`` at ``K_ratio_floor K0``."""
        return self.nu * self.U / (self.K_ratio_floor * self.clean_permeability)

    def peak_speed(self) -> float:
        """The fastest pore speed expected at the floor (module docstring)."""
        phi = 1.0 - self.pack.solid_volume_fraction()
        return PEAK_OVER_INTERSTITIAL * (self.U / phi) / math.sqrt(self.K_ratio_floor)

    def sound_speed(self) -> float:
        """``c``: the larger of the Mach and the density-variation limits."""
        c_density = math.sqrt(self.final_force() * self.pack.L / self.density_variation_max)
        return max(self.peak_speed() / self.Ma_max, c_density)

    def parameters(self) -> dict[str, Any]:
        """The Config3D fields (and ``snapshot_times``, s) of the run these groups give."""
        U, ts = self.U, self.time_scale
        r_min, r_max = self.radii
        data: dict[str, Any] = {
            "geometry": self.geometry, "spacings": self.spacings,
            "rho0": self.rho0, "mu": self.mu, "c": self.sound_speed(),
            "drive": "rate", "U": U, "g": self.nu * U / self.clean_permeability,
            "Dc": U * self.d / self.Pe, "V_cr": self.V_cr_over_U * U,
            "C_cr_ratio": self.C_cr_ratio, "capture_factor": self.capture_over_h,
            "deposit_viscosity_factor": self.deposit_viscosity_ratio,
            "V_release": self.V_release_over_V_cr * self.V_cr_over_U * U,
            "capture_time": self.capture_time * ts if self.capture_time > 0 else None,
            "deposition": True, "reentrainment": True,
            "t_end": self.t_end * ts, "spinup_time": self.spinup * ts,
            "steady_min_time": self.steady_after * ts,
            "snapshot_times": [float(t) * ts for t in self.snapshot_times],
        }
        if self.geometry in LATTICES:
            data.update(solid_fraction=self.solid_fraction, L=self.pack.L)
        else:
            data.update(n_beads=self.n_beads, r_min=r_min, r_max=r_max,
                        porosity=self.porosity, seed=self.seed)
        data.update(self.extra)
        return data

    def config(self) -> Config3D:
        """The validated Config3D (without the snapshot times)."""
        cfg = Config3D(**{k: v for k, v in self.parameters().items() if k != "snapshot_times"})
        cfg.validate()
        return cfg

    def report(self) -> dict[str, Any]:
        """The chosen dimensional values and the cost per unit of ``t U / L``."""
        cfg = self.config()
        assert cfg.c is not None
        dx = cube_spacing(self.pack.L, requested_spacing(cfg, self.pack.L))
        limits = time_step_limits(cfg, dx, cfg.h_factor * dx, cfg.c)
        dt = min(limits.values())
        return {"U": self.U, "time_scale_s": self.time_scale, "L": self.pack.L, "c": cfg.c,
                "Dc": cfg.Dc, "V_cr": cfg.V_cr, "K0_estimate": self.clean_permeability,
                "peak_speed_estimate": self.peak_speed(), "Ma_at_U": self.U / cfg.c,
                "dt": dt, "limiting_step": min(limits, key=limits.__getitem__),
                "steps_per_time_unit": self.time_scale / dt}
