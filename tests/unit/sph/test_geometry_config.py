import math

import numpy as np
import pytest

from worker.sph.config import SPHConfig, dimensionless_groups, gebart_square, warnings_for
from worker.sph.geometry import STAGGERED_OFFSET, build_geometry, signed_distance
from worker.sph.kernel import KIND_FLUID, KIND_WALL


def test_paper_geometry_counts_and_porosity():
    g = build_geometry(SPHConfig(nx=4, ny=1))
    assert g.dx == pytest.approx(2.5e-4 / 60)
    assert g.n_fluid == 7184                      # the paper's "about 7,700 particles"
    assert abs(g.porosity_discrete - 0.4973) < 0.005
    assert g.porosity_geometric == pytest.approx(1 - math.pi * 0.8 ** 2 / 4)
    sd = np.array([signed_distance(a, b, g.gtype, g.gparams) for a, b in zip(g.x, g.y)])
    assert (sd[g.kind == KIND_FLUID] > 0).all()
    walls = sd[g.kind == KIND_WALL]
    assert (walls <= 0).all() and walls.min() > -g.h


@pytest.mark.parametrize("D,S,nx,ny", [(1.0e-4, 2.5e-4, 2, 3), (2.3e-4, 2.5e-4, 1, 1),
                                       (0.5e-4, 1.0e-4, 3, 1)])
def test_any_grain_size_and_cell_count(D, S, nx, ny):
    cfg = SPHConfig(D=D, S=S, nx=nx, ny=ny, dx=S / 24)
    g = build_geometry(cfg)
    phi = 1 - math.pi * D * D / (4 * S * S)
    assert g.Lx == pytest.approx(nx * S) and g.Ly == pytest.approx(ny * S)
    assert abs(g.porosity_discrete - phi) < 0.03
    assert g.n_wall > 0 and g.n_fluid > 0


def test_invalid_configs_are_rejected():
    with pytest.raises(ValueError):
        SPHConfig(D=3e-4, S=2.5e-4).validate()
    with pytest.raises(ValueError):
        SPHConfig.from_dict({"not_a_field": 1})
    with pytest.raises(ValueError):
        build_geometry(SPHConfig(nx=1, dx=2.5e-4 / 6))   # domain under 3 kernel supports


def test_time_step_is_the_minimum_of_the_limits():
    cfg = SPHConfig()
    lim = cfg.time_step_limits()
    assert lim["acoustic"] == pytest.approx(0.3 * cfg.dx_effective / 0.2)
    # the stiffest coupling is the fluid-deposit pair viscosity: harmonic 2 k / (1 + k) mu
    assert lim["viscous"] == pytest.approx(0.04 * cfg.h ** 2 / (20 / 11 * 1e-6))
    arith = SPHConfig(deposit_pair_viscosity="arithmetic").time_step_limits()
    assert arith["viscous"] == pytest.approx(0.04 * cfg.h ** 2 / (5.5 * 1e-6))
    assert cfg.time_step() == min(lim.values())
    assert SPHConfig(deposition=False).time_step() == pytest.approx(0.04 * cfg.h ** 2 / 1e-6)
    assert SPHConfig(deposition=False, dx=2e-5).time_step() == pytest.approx(0.3 * 2.5e-4 / 12 / 0.2)
    with pytest.raises(ValueError):
        SPHConfig(dt=1.0).time_step()


def test_groups_and_warnings():
    cfg = SPHConfig()
    k = gebart_square(cfg.D, cfg.S)
    assert 1.1e-10 < k < 1.35e-10                     # Gebart runs ~9 % above 1.143e-10
    gr = dimensionless_groups(cfg)
    assert gr["Ma"] == pytest.approx(gr["U"] / 0.2)
    assert gr["Re"] == pytest.approx(gr["U"] * 2e-4 / 1e-6)
    assert warnings_for(gr) == []
    fast = dimensionless_groups(cfg, U=0.05)
    msgs = warnings_for(fast, max_density_error=0.02)
    assert any("Mach" in m for m in msgs) and any("density" in m for m in msgs)
    assert not any("throat" in m for m in msgs)             # 12 spacings at S/dx = 60
    coarse = dimensionless_groups(SPHConfig(dx=2.5e-4 / 16))  # 3.2 spacings across
    assert any("throats are 3.2 spacings" in m for m in warnings_for(coarse))


def test_table3_example_parses():
    from pathlib import Path
    root = Path(__file__).resolve().parents[3]
    cfg = SPHConfig.from_file(root / "examples" / "sph" / "paper_table3.toml")
    assert cfg.rho0 == 1e3 and cfg.Cr == 0.3 and cfg.c == 0.2 and cfg.nx == 4


def _throat_gaps(g, S: float) -> tuple[float, float]:
    """The gaps, in spacings, from the two walls of the throat above the grain (its top and,
    through the periodic edge, its bottom) to the nearest fluid site, along the column of
    sites nearest the line through the grain centres, measured from the built particles."""
    col = (g.kind == KIND_FLUID) & (np.abs(g.x - S / 2) == np.abs(g.x - S / 2).min())
    sd = np.array([signed_distance(a, b, g.gtype, g.gparams) for a, b in zip(g.x[col], g.y[col])])
    above = g.y[col] > S / 2
    return float(sd[above].min()) / g.dx, float(sd[~above].min()) / g.dx


@pytest.mark.parametrize("n", [30, 45, 60, 80])
def test_staggered_lattice_puts_a_throats_walls_half_a_spacing_apart_in_phase(n):
    """With the fitted walls the lattice crosses the two walls of every throat half a spacing
    apart in phase (geometry.STAGGERED_OFFSET), so their phase-dependent errors do not add.
    The column measured is a quarter spacing off the centre line, where the surface is not
    quite level: the phases differ from 1/2 by under 5e-4 at these S/dx (measured), bound
    5e-3. With the paper's wall condition the lattice stays cell-centred and the two walls
    sit at the same phase (to round-off)."""
    S = 2.5e-4
    for c in np.linspace(0.1, 0.65, 23):
        cfg = SPHConfig(D=S * math.sqrt(4 * c / math.pi), S=S, nx=1, ny=1, dx=S / n,
                        deposition=False, wall_condition="surface")
        g = build_geometry(cfg)
        assert g.lattice_offset == STAGGERED_OFFSET
        top, bottom = _throat_gaps(g, S)
        assert abs((top - bottom) % 1.0 - 0.5) < 5e-3, (c, top, bottom)
        cfg.wall_condition = "paper"                # its no-slip is at the wall particles
        g = build_geometry(cfg)
        assert g.lattice_offset == 0.5
        top, bottom = _throat_gaps(g, S)
        assert abs(top - bottom) < 1e-9, (c, top, bottom)
