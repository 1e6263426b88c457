"""The 3-D solver's parameter table: unit, range and description of every
:class:`~worker.sph.solver3d.Config3D` field, for the API's 3-D parameter schema and the
new-run form's 3-D choice.

A field that means what its 2-D namesake means (the fluid, the numerics, the asphaltene
rule) takes its entry from :data:`worker.sph.parameters.PARAMETERS`; the 3-D geometry, and
the fields whose default or meaning differs in 3-D (``g`` and ``t_end`` may be left to the
sizing rule, ``c`` to the matched sound speed), have their own entries here.
"""

from __future__ import annotations

import dataclasses

from worker.sph.config import PAIR_VISCOSITIES, WALL_CONDITIONS
from worker.sph.parameters import GROUPS, PARAMETERS, Parameter
from worker.sph.solver3d import DENSITY_DIFFUSIONS_3D, DRIVES_3D, GEOMETRIES_3D, Config3D

#: Fields of the 3-D run file that the service adds to Config3D's (the run's outputs).
RUN_FIELDS_3D = ("snapshot_times",)

OWN_3D: dict[str, Parameter] = {
    "geometry": Parameter("", "sc, bcc, fcc: one unit cell of a cubic array of spheres; "
                          "random: a periodic random pack of beads; channel: plane gap"),
    "solid_fraction": Parameter("", "solid volume fraction of a cubic array", gt=0, le=0.74),
    "L": Parameter("m", "cube side of a cubic array's unit cell", gt=0, le=1e-2),
    # The pack is built when a request is checked: 200 beads take about 0.5 s, 1,000 about
    # 6 s (the generator's rearrangement is O(n^2) a sweep), so a request stops at 200; the
    # CLI and the Python API take any number.
    "n_beads": Parameter("", "beads in a random pack", ge=2, le=200),
    "r_min": Parameter("m", "smallest bead radius (random pack)", gt=0, le=1e-2),
    "r_max": Parameter("m", "largest bead radius (random pack; uniform in between)", gt=0,
                       le=1e-2),
    "porosity": Parameter("", "target porosity of a random pack", ge=0.1, le=0.95),
    "seed": Parameter("", "random pack's seed (same seed, same pack)", ge=0, le=2**31 - 1),
    "channel_gap": Parameter("m", "plate spacing (channel)", gt=0, le=1e-2),
    "dx": Parameter("m", "particle spacing (when spacings is unset)", gt=0, le=1e-3),
    "crevice_share": Parameter("", "pack fluid sites whose kernel sum is less fluid than "
                               "this (the wedges where beads touch) are made wall (0: off)",
                               ge=0, le=0.49),
    "spacings": Parameter("", "particle spacings per cube side (pack) or across the gap "
                          "(channel); fixes dx", ge=4, le=200),
    "c": Parameter("m/s", "artificial sound speed (unset: matched, the acoustic and viscous "
                   "steps equal)", gt=0, le=1e3),
    "g": Parameter("m/s2", "body force along +x (unset: sized for a superficial velocity of "
                   "0.005 c on the estimated K and g L / c^2 <= 0.003)", gt=0, le=1e3),
    "t_end": Parameter("s", "simulated time, the ceiling in steady mode (unset: 30 acoustic "
                       "crossings of the cube)", gt=0),
    "wall_extrapolation_cap": Parameter("", "cap of the wall velocity extrapolation (unset: "
                                        "3, or 1.5 for a random pack)", gt=0, le=100),
    "sample_every": Parameter("steps", "steps between time-series samples", ge=1, le=100000),
    "wall_condition": Parameter("", "surface: grain walls carry a second-order fit of the "
                                "fluid's velocity and pressure in the frame of the exact "
                                "surface (cubic arrays and the channel, without "
                                "deposition); paper: the linear extrapolation with its cap"),
}


def parameter_3d(name: str) -> Parameter:
    """The table entry of a 3-D field: its own, else its 2-D namesake's."""
    return OWN_3D.get(name) or PARAMETERS[name]


PARAMETERS_3D: dict[str, Parameter] = {
    f.name: parameter_3d(f.name) for f in dataclasses.fields(Config3D)}
PARAMETERS_3D["snapshot_times"] = PARAMETERS["snapshot_times"]

#: The allowed values of the 3-D solver's string-valued choices.
CHOICES_3D: dict[str, list[str]] = {
    name: values for name, values in (
        ("geometry", list(GEOMETRIES_3D)), ("drive", list(DRIVES_3D)),
        ("density_diffusion", list(DENSITY_DIFFUSIONS_3D)),
        ("deposit_pair_viscosity", list(PAIR_VISCOSITIES)),
        ("wall_condition", list(WALL_CONDITIONS))) if name in PARAMETERS_3D}

#: Unit, range and description of every group of a 3-D run by groups
#: (:class:`~worker.sph.similarity3d.SimilaritySpec3D`); the names shared with 2-D mean the
#: same with the bead diameter ``d`` for ``D`` and the cube side ``L`` for ``S``.
GROUPS_3D: dict[str, Parameter] = {
    "geometry": Parameter("", "sc, bcc, fcc: one unit cell of a cubic array of spheres; "
                          "random: a periodic random pack of beads"),
    "solid_fraction": OWN_3D["solid_fraction"],
    "n_beads": OWN_3D["n_beads"],
    "size_ratio": Parameter("", "r_min / r_max of a random pack (radii uniform in between)",
                            gt=0, le=1),
    "porosity": OWN_3D["porosity"],
    "seed": OWN_3D["seed"],
    "spacings": Parameter("", "resolution: particle spacings per cube side", ge=4, le=200),
    "Re": Parameter("", "U d / nu (U superficial, d the bead diameter)", gt=0, le=10),
    "Pe": Parameter("", "U d / Dc", gt=0, le=1e7),
    "V_cr_over_U": GROUPS["V_cr_over_U"],
    "C_cr_ratio": GROUPS["C_cr_ratio"],
    "capture_over_h": GROUPS["capture_over_h"],
    "deposit_viscosity_ratio": GROUPS["deposit_viscosity_ratio"],
    "V_release_over_V_cr": GROUPS["V_release_over_V_cr"],
    "capture_time": Parameter("L/U", "attachment time of a qualifying floc (0: at once)",
                              ge=0, le=1e3),
    "Ma_max": Parameter("", "Mach number at the fastest pore speed expected", gt=0, le=0.3),
    "density_variation_max": GROUPS["density_variation_max"],
    "K_ratio_floor": GROUPS["K_ratio_floor"],
    "t_end": Parameter("L/U", "injection time", gt=0, le=1e4),
    "spinup": Parameter("L/U", "flow establishment before injection", ge=0, le=1e3),
    "steady_after": Parameter("L/U", "steady mode never stops before this injection time "
                              "(deposits form in bursts as the injected fluid arrives)",
                              ge=0, le=1e4),
    "snapshot_times": Parameter("L/U", "snapshot times"),
    "d": Parameter("m", "bead diameter (sets the scale only)", gt=0, le=1e-2),
    "mu": GROUPS["mu"],
    "rho0": GROUPS["rho0"],
}
