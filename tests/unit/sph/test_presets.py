"""The shipped run files are the presets, and the CLI runs a file by its groups."""

from __future__ import annotations

from pathlib import Path

from worker.sph.presets import PAPER_FIGURE7, presets
from worker.sph.similarity import config_from_file

EXAMPLES = Path(__file__).resolve().parents[3] / "examples" / "sph"


def test_paper_figure7_file_is_the_preset():
    assert config_from_file(EXAMPLES / "paper_figure7.toml") == PAPER_FIGURE7.to_config()


def test_paper_figure7_is_the_papers_geometry_at_constant_rate():
    cfg = presets()["paper_figure7"].config
    assert (cfg.D, cfg.S, cfg.nx, cfg.ny) == (2.0e-4, 2.5e-4, 4, 1)
    assert round(cfg.S / cfg.dx_effective) == 60
    assert cfg.drive == "rate" and cfg.deposition and cfg.reentrainment
    # the Mach limit at the fastest throat speed the groups predict is respected
    assert PAPER_FIGURE7.peak_speed() / cfg.c <= PAPER_FIGURE7.Ma_max * (1 + 1e-12)


def test_table3_preset_is_the_solvers_defaults():
    from worker.sph import SPHConfig

    assert presets()["paper_table3"].config == SPHConfig()


def test_steady_permeability_example_is_the_recipe():
    """The steady-permeability file: rate drive, steady mode, the fitted walls, Verlet, and a
    sound speed at which the acoustic step is the viscous one (within 5 %): a larger c would
    cost steps, a smaller one leaves the acoustic modes closer to the flow's time scale."""
    from worker.sph import SPHConfig

    cfg = SPHConfig.from_file(EXAMPLES / "steady_permeability.toml")
    assert cfg == presets()["steady_permeability"].config
    assert cfg.drive == "rate" and cfg.stop_when_steady and not cfg.deposition
    assert (cfg.wall_condition, cfg.density_diffusion, cfg.integrator) == (
        "surface", "antuono", "verlet")
    limits = cfg.time_step_limits()
    assert limits["viscous"] <= limits["acoustic"] <= 1.05 * limits["viscous"]
