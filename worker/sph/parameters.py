"""The solver's parameter table: unit, range and description of every :class:`SPHConfig`
field and every :class:`SimilaritySpec` group.

One source for the API's parameter schema (``backend/specs/simulations.py``), the new-run
form (``GET /api/v1/simulations/parameters``) and the configuration table of ``docs/sph.md``
(:func:`markdown_table`; a test keeps the document current).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from worker.sph.config import (
    DENSITY_DIFFUSIONS,
    DRIVES,
    GEOMETRIES,
    INTEGRATORS,
    PAIR_VISCOSITIES,
    WALL_CONDITIONS,
    SPHConfig,
)

#: Snapshots a run request that names none gets: this many, evenly spaced over [0, t_end].
DEFAULT_SNAPSHOTS = 11


@dataclass(frozen=True)
class Parameter:
    """Unit, description and allowed range of one parameter (bounds as pydantic's ge/gt/le)."""

    unit: str
    description: str
    ge: float | None = None
    gt: float | None = None
    le: float | None = None


PARAMETERS: dict[str, Parameter] = {
    "geometry": Parameter("", "array: periodic square array of grains; channel: plane gap"),
    "D": Parameter("m", "grain diameter", gt=0, le=1e-2),
    "S": Parameter("m", "grain centre spacing (> D)", gt=0, le=1e-2),
    "nx": Parameter("", "grain cells along the flow", ge=1, le=64),
    "ny": Parameter("", "grain cells across the flow", ge=1, le=64),
    "channel_width": Parameter("m", "fluid gap between the plates (channel)", gt=0, le=1e-2),
    "channel_length": Parameter("m", "periodic length along the flow (channel)", gt=0,
                                le=1e-2),
    "dx": Parameter("m", "particle spacing (adjusted to tile the cell)", gt=0, le=1e-3),
    "h_factor": Parameter("dx", "kernel support radius h / dx", ge=1.5, le=4),
    "wall_depth_factor": Parameter("h", "wall layers below the grain surface", ge=1, le=3),
    "rho0": Parameter("kg/m3", "reference density", gt=0, le=1e5),
    "mu": Parameter("Pa s", "dynamic viscosity", gt=0, le=10),
    "Dc": Parameter("m2/s", "floc diffusivity", ge=0, le=1e-3),
    "g": Parameter("m/s2", "body-force acceleration driving the flow along +x", gt=0,
                   le=1e3),
    "drive": Parameter("", "force: constant body force g; rate: constant Darcy velocity "
                       "(U or Re), g adjusted during the run"),
    "U": Parameter("m/s", "target superficial (Darcy) velocity (drive rate)", gt=0, le=10),
    "Re": Parameter("", "target Reynolds number U D / nu, instead of U (drive rate)", gt=0,
                    le=100),
    "drive_response_time": Parameter("s", "time constant of the rate controller (default: "
                                     "2 viscous relaxation times or 2 acoustic crossings)",
                                     gt=0),
    "g_max": Parameter("m/s2", "largest force the rate drive applies (default: the "
                       "step's body-force limit)", gt=0),
    "deposit_pair_viscosity": Parameter("", "viscosity of a fluid-deposit pair: harmonic "
                                        "(2 k / (1 + k) mu) or arithmetic ((1 + k) / 2 mu) mean"),
    "capture_time": Parameter("s", "a floc meeting the capture conditions attaches at the "
                              "rate 1 / capture_time (unset: at once)", gt=0),
    "capture_relax_time": Parameter("s", "a new deposit's velocity ramps to zero over this "
                                    "time (default 10 h / c)", ge=0),
    "enclosed_share": Parameter("", "fluid next to a deposit with less than this fluid "
                                "share of its kernel joins it (0: off)", ge=0, le=0.49),
    "seal_pockets": Parameter("", "fluid cut off from every flow path by deposits joins "
                              "them"),
    "c": Parameter("m/s", "artificial sound speed", gt=0, le=1e3),
    "Cr": Parameter("", "Courant number of the acoustic time step", gt=0, le=1),
    "dt": Parameter("s", "time step override (must not exceed the stability limits)", gt=0),
    "viscous_coefficient": Parameter("", "viscous time-step coefficient", gt=0, le=0.25),
    "delta": Parameter("", "delta-SPH density diffusion coefficient", ge=0, le=1),
    "shift_A": Parameter("", "particle shifting coefficient (0: off)", ge=0, le=10),
    "volume_correction": Parameter("", "keep the fluid volume at its initial value"),
    "C_in": Parameter("any", "injected floc concentration", gt=0, le=1e6),
    "C_cr_ratio": Parameter("C_in", "critical concentration C_cr / C_in", ge=0, le=1),
    "V_cr": Parameter("m/s", "critical speed: slower flocs may deposit", ge=0, le=10),
    "capture_factor": Parameter("h", "capture distance / h", gt=0, le=1),
    "deposit_viscosity_factor": Parameter("mu", "deposit viscosity / mu", ge=1, le=1e4),
    "deposition": Parameter("", "deposition rule on"),
    "deposition_every": Parameter("steps", "apply the deposition rule every N steps", ge=1,
                                  le=1000),
    "reentrainment": Parameter("", "release deposits under high shear"),
    "V_release": Parameter("m/s", "release speed (default 2 V_cr)", ge=0, le=10),
    "release_exposure": Parameter("", "minimum fluid share of a deposit's kernel sum to be "
                                  "released", ge=0, le=1),
    "deposit_min_age": Parameter("s", "a deposit may be released only after this long "
                                 "(default h / V_release)", ge=0),
    "recapture_delay": Parameter("s", "a released particle may deposit again only after "
                                 "this long (default h / V_release)", ge=0),
    "integrator": Parameter("", "midpoint: second-order predictor-corrector; verlet: one "
                            "pass per step, first order in viscous transients"),
    "sort_every": Parameter("steps", "steps between re-orderings of the particles by cell "
                            "(speed only; 0: never)", ge=0, le=1_000_000),
    "t_end": Parameter("s", "simulated injection time (the ceiling in steady mode)", gt=0),
    "stop_when_steady": Parameter("", "stop once K (and, in a deposition run, the deposit "
                                  "count, > 0 throughout) has levelled off over the trailing "
                                  "window (at least 8 samples); t_end is the ceiling; "
                                  "summary.json's steady says when (steady.py)"),
    "steady_tolerance": Parameter("", "levelled: spread (max - min) / mean over the window "
                                  "at most this, and the window's trend times the drive's "
                                  "settling time (the change still to come on an exponential "
                                  "tail) at most this too", gt=0, le=0.5),
    "steady_window": Parameter("", "the trailing window, as a fraction of the run time so "
                               "far", gt=0, le=0.5),
    "steady_min_time": Parameter("s", "never stop before this injection time", ge=0),
    "spinup_time": Parameter("s", "flow establishment before injection", ge=0),
    "inject": Parameter("", "inflow concentration rule on"),
    "series_every": Parameter("steps", "steps between time-series samples", ge=1, le=100000),
    "snapshot_times": Parameter("s", f"injection times of particle snapshots (default "
                                f"{DEFAULT_SNAPSHOTS} evenly over [0, t_end])"),
    "skin_factor": Parameter("h", "neighbour-list skin / h", ge=0, le=1),
    "wall_condition": Parameter("", "surface: no-slip and pressure condition on the grain "
                                "surface to third order (local fits); paper: the "
                                "paper's kernel-averaged extrapolation (11)"),
    "density_diffusion": Parameter("", "antuono: delta-SPH with the density-gradient "
                                   "correction (no spurious mass source at walls); "
                                   "molteni: the uncorrected term"),
    "fit_deposit_surfaces": Parameter("", "with wall_condition surface, deposits get the "
                                      "fitted no-slip too, on a plane half a spacing before "
                                      "their nearest fluid (off: deposits at rest, v = 0)"),
    "wall_extrapolation_cap": Parameter("", "cap of the wall velocity extrapolation "
                                        "(wall_condition paper)", gt=0, le=100),
    "lattice_pair": Parameter("", "step the geometry on two lattices at once, offset dx/8 "
                              "and 3dx/8, and report the mean K (the lattice-phase error's "
                              "first three harmonics cancel; twice the cost; an array with "
                              "wall_condition surface and no deposition); summary.json's "
                              "lattice_pair gives each lattice's K"),
    "wall_iterations": Parameter("", "sweeps of the wall pressure condition per stage",
                                 ge=1, le=20),
    # run control: set by the service for runs through the API, by the user on the CLI
    "checkpoint_every": Parameter("steps", "steps between checkpoints (0: none)", ge=0),
    "chunk_steps": Parameter("steps", "steps per call between progress checks", ge=1),
    "threads": Parameter("", "numba threads", ge=1),
}

#: The allowed values of the solver's string-valued choices.
CHOICES: dict[str, list[str]] = {"geometry": list(GEOMETRIES), "integrator": list(INTEGRATORS),
           "drive": list(DRIVES), "deposit_pair_viscosity": list(PAIR_VISCOSITIES),
           "wall_condition": list(WALL_CONDITIONS),
           "density_diffusion": list(DENSITY_DIFFUSIONS)}

#: Ranges and descriptions of the groups; defaults come from SimilaritySpec (one source).
GROUPS: dict[str, Parameter] = {
    "Re": Parameter("", "U D / nu", gt=0, le=10),
    "Pe": Parameter("", "U D / Dc", gt=0, le=1e7),
    "V_cr_over_U": Parameter("", "critical capture speed / U", gt=0, le=1e3),
    "C_cr_ratio": Parameter("", "C_cr / C_in", ge=0, le=1),
    "capture_over_h": Parameter("", "capture distance / h", gt=0, le=1),
    "deposit_viscosity_ratio": Parameter("", "deposit mu / mu", ge=1, le=1e4),
    "D_over_S": Parameter("", "grain diameter / spacing", ge=0.05, le=0.99),
    "S_over_dx": Parameter("", "resolution: spacings per cell", ge=12, le=400),
    "V_release_over_V_cr": Parameter("", "release speed / V_cr", ge=1, le=100),
    "capture_time": Parameter("S/U", "attachment time of a qualifying floc", gt=0, le=1e3),
    "Ma_max": Parameter("", "Mach number at the fastest throat speed", gt=0, le=0.3),
    "density_variation_max": Parameter("", "target max |rho/rho0 - 1|", gt=0, le=0.1),
    "K_ratio_floor": Parameter("", "the rate is held down to this K/K_init (sizes c)",
                               ge=1e-3, le=1),
    "t_end": Parameter("S/U", "injection time", gt=0, le=1e4),
    "spinup": Parameter("S/U", "flow establishment before injection", ge=0, le=1e3),
    "snapshot_times": Parameter("S/U", "snapshot times"),
    "S": Parameter("m", "grain spacing (sets the scale only)", gt=0, le=1e-2),
    "mu": Parameter("Pa s", "viscosity (sets the scale only)", gt=0, le=10),
    "rho0": Parameter("kg/m3", "density (sets the scale only)", gt=0, le=1e5),
}


def _number(value: float) -> str:
    return f"{value:g}"


def range_text(name: str, spec: Parameter) -> str:
    """The allowed values as text: the choices, or the bounds (``> 0, <= 0.01``)."""
    if name in CHOICES:
        return ", ".join(f'"{c}"' for c in CHOICES[name])
    parts = []
    if spec.gt is not None:
        parts.append(f"> {_number(spec.gt)}")
    if spec.ge is not None:
        parts.append(f">= {_number(spec.ge)}")
    if spec.le is not None:
        parts.append(f"<= {_number(spec.le)}")
    return ", ".join(parts)


def _default_text(value: Any) -> str:
    if value is None:
        return "None"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, float):
        return _number(value)
    return str(value)


def markdown_table() -> str:
    """The configuration table of ``docs/sph.md``: every :class:`SPHConfig` field in order."""
    defaults = SPHConfig()
    rows = ["| field | default | unit | allowed | meaning |", "| --- | --- | --- | --- | --- |"]
    for f in dataclasses.fields(SPHConfig):
        spec = PARAMETERS[f.name]
        rows.append(f"| {f.name} | {_default_text(getattr(defaults, f.name))} | {spec.unit} "
                    f"| {range_text(f.name, spec)} | {spec.description} |")
    return "\n".join(rows) + "\n"


if __name__ == "__main__":   # python -m worker.sph.parameters > the table for docs/sph.md
    print(markdown_table(), end="")
