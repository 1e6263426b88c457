"""Named run configurations the form and the CLI start from.

* ``paper_figure7``: the paper's deposition run (Figures 5-7) through its dimensionless
  groups (spec "similarity"): the paper's geometry (D = 200 um, S = 250 um, four grains in a
  row) and resolution (S/dx = 60), constant rate, deposition and re-entrainment on, in
  steady mode (it stops once K/K_init and the deposit count have each varied by at most 2 %
  over the last quarter of the run, at the latest at 4 S/U). Its choice of groups is
  explained in ``docs/sph-figure7.md``; ``examples/sph/paper_figure7.toml`` is the same
  configuration as a file (a test keeps them equal).
* ``paper_table3``: the paper's Table 3 taken literally (repaired as in the spec), which at
  its own g cannot reach the deposition time scale in any affordable run.
* ``steady_permeability``: the permeability of one cell of the paper's array in the fewest
  steps (rate drive, fitted walls, Verlet, the sound speed matched to the viscous step,
  steady mode); ``examples/sph/steady_permeability.toml`` is the same configuration as a file
  (a test keeps them equal; docs/sph-validation.md, "Steady mode").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from worker.sph.config import SPHConfig, toml_value
from worker.sph.similarity import SimilaritySpec

#: The Figure 7 run by its groups (see docs/sph-figure7.md for the choice of each).
PAPER_FIGURE7 = SimilaritySpec(
    Re=1.0, Pe=200.0, V_cr_over_U=1.67, C_cr_ratio=0.5, capture_over_h=1.0,
    deposit_viscosity_ratio=10.0, D_over_S=0.8, S_over_dx=60.0, V_release_over_V_cr=3.0,
    capture_time=0.1, Ma_max=0.1, density_variation_max=0.03, K_ratio_floor=0.15, t_end=4.0,
    spinup=0.05, snapshot_times=[0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0],
    extra={"nx": 4, "ny": 1, "series_every": 200, "deposition_every": 4,
           "stop_when_steady": True, "steady_tolerance": 0.02})


def steady_permeability() -> SPHConfig:
    """One cell of the paper's array, run until K has levelled off (docs/sph-validation.md);
    a new object on each call (configurations are mutable)."""
    return SPHConfig(
        geometry="array", D=2.0e-4, S=2.5e-4, nx=1, ny=1, dx=2.5e-4 / 60, drive="rate",
        Re=0.01, c=0.28, integrator="verlet", wall_condition="surface",
        density_diffusion="antuono", deposition=False, inject=False, t_end=5.0e-3,
        stop_when_steady=True, steady_tolerance=0.005, series_every=20, lattice_pair=True)


def similarity_toml(spec: SimilaritySpec, header: list[str]) -> str:
    """A ``[similarity]`` run file for the CLI and the API (groups, then run control)."""
    lines = [f"# {line}" for line in header] + ["[similarity]"]
    for name, value in spec.to_dict().items():
        lines.append(f"{name} = {toml_value(value)}")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Preset:
    name: str
    title: str
    description: str
    groups: SimilaritySpec | None
    config: SPHConfig

    def parameters(self) -> dict[str, Any]:
        return self.config.to_dict()


def presets() -> dict[str, Preset]:
    return {
        "paper_figure7": Preset(
            "paper_figure7", "The paper's Figure 7 (constant rate, by its groups)",
            "Four grains at the paper's geometry and resolution; deposition and "
            "re-entrainment at constant Darcy velocity until K levels off (at most 4 S/U): "
            "K flat, then falling as the grains take deposits in turn, then stable.",
            PAPER_FIGURE7, PAPER_FIGURE7.to_config()),
        "paper_table3": Preset(
            "paper_table3", "The paper's Table 3, literally",
            "Table 3 as printed (repaired): constant force g = 1e-2 m/s2; at this g the "
            "injected front needs ~200 s per cell, so 10 ms show no deposition.",
            None, SPHConfig()),
        "steady_permeability": Preset(
            "steady_permeability", "Steady permeability of one cell",
            "One cell of the paper's array (D = 200 um, S = 250 um, S/dx = 60) in Stokes flow "
            "at a constant Darcy velocity, stopped once K has levelled off to 0.5 %; K is the "
            "mean of two lattices offset dx/8 and 3dx/8, which cancels most of the error "
            "from where the lattice falls (some seconds of CPU; within 0.5 % of the "
            "finite-element value).",
            None, steady_permeability()),
    }
