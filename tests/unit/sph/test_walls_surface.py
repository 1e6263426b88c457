"""The fitted wall treatment (``wall_condition = "surface"`` with Antuono's delta-SPH)
against exact and finite-element references, at coarse resolutions (fine ones:
validation/sph_walls.py, docs/sph-validation.md section 2a)."""

import math

import numpy as np
import pytest

from worker.sph import SPHConfig, geometry, run
from worker.sph.geometry import build_geometry
from worker.sph.integrator import Solver, State
from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID, KIND_WALL

#: K / S^2 at c = 0.6, 0.64 and 0.65 from validation/stokes_fe.py (Taylor-Hood P2/P1,
#: converged to ~1e-6, 4e-7 (n = 64 against 128) and ~7e-6 relative).
K_FE = {0.6: 5.670307e-04, 0.64: 2.961977e-04, 0.65: 2.454073e-04}
NEW = {"wall_condition": "surface", "density_diffusion": "antuono"}


def test_surface_fit_reproduces_a_poiseuille_extension_exactly():
    """On a plate, the wall velocities of a parabola u = G d (H - d) with the curvature the
    body force sets (mu u'' = -rho g) are the parabola's own continuation to round-off:
    the fit holds every field of that class. The paper's condition (linear in d) cannot:
    it is checked to miss by > 1 % of the wall value, so the test can fail."""
    H = 1.0e-4
    cfg = SPHConfig(geometry="channel", channel_width=H, dx=H / 20, deposition=False,
                    inject=False, **NEW)
    geom = build_geometry(cfg)
    st = State.initial(cfg, geom)
    solver = Solver(cfg, geom, st)
    yy = np.mod(st.y, geom.Ly)
    y_wall = np.where(yy > H + 0.5 * (geom.Ly - H), yy - geom.Ly, yy)  # below the lower plate < 0
    u = cfg.g / (2 * cfg.nu) * y_wall * (H - y_wall)
    st.vx[:] = np.where(st.kind == KIND_FLUID, u, 0.0)
    st.vy[:] = 0.0
    solver._wall_pass(st.x, st.y, st.vx, st.vy, st.rho)
    w = (st.kind == KIND_WALL) & (np.abs(solver.vwx) > 0)
    assert w.sum() > 20
    err = np.abs(solver.vwx[w] - u[w]) / np.abs(u[w])
    assert err.max() < 1e-9, err.max()
    cfg.wall_condition = "paper"
    solver._wall_pass(st.x, st.y, st.vx, st.vy, st.rho)
    assert (np.abs(solver.vwx[w] - u[w]) / np.abs(u[w])).max() > 0.01


def test_plane_poiseuille_to_round_off_at_ten_across():
    """Plane Poiseuille, 10 particles across: the paper's condition is 1.2 % off here
    (docs/sph-validation.md); the fitted wall holds the parabola, so what is left is the
    transient's residual after 1.2 H^2/nu (exp(-1.2 pi^2) ~ 7e-6). Bound 1e-4."""
    H = 1.0e-4
    cfg = SPHConfig(geometry="channel", channel_width=H, channel_length=1e-4, dx=H / 10,
                    deposition=False, inject=False, t_end=1.2 * H * H / 1e-6,
                    series_every=500, **NEW)
    st = run(cfg).state
    f = st.kind == KIND_FLUID
    ua = cfg.g / (2 * cfg.nu) * st.y[f] * (H - st.y[f])
    err = np.abs(st.vx[f] - ua).max() / ua.max()
    assert err < 1e-4, err


def _array_error(n: int, c: float = 0.6, t_end: float = 6e-3, **options) -> float:
    S = 2.5e-4
    D = S * math.sqrt(4 * c / math.pi)
    cfg = SPHConfig(D=D, S=S, nx=1, ny=1, dx=S / n, deposition=False, inject=False,
                    t_end=t_end, series_every=10, **options)
    K = run(cfg).series["K"]
    return float(K[3 * len(K) // 4:].mean()) / (S * S) / K_FE[c] - 1.0


def test_narrow_throat_coarse_and_converging():
    """c = 0.6: the throat is 0.126 S wide, 5.0 spacings at S/dx = 40, 7.6 at 60, on the
    staggered lattice (below). Measured (6 ms, 6 decay times of the slowest acoustic mode):
    +0.60 % at 40 and +0.18 % at 60 (observed order 3.0); the second-order fit of before
    2026-12-23 gave +1.21 % at 30 and +0.52 % at 60 here (its error followed where the
    lattice fell more than the spacing), the paper's treatment +19 % at 40 and +8.5 % at 60.
    Bounds: 1.2 % at 40 and 0.4 % at 60 (about twice the measured, and under the second-order
    fit's 0.52 % at 60), and the error at 60 under 0.45 of that at 40 (an observed order of
    at least 2)."""
    e40 = _array_error(40, **NEW)
    e60 = _array_error(60, **NEW)
    assert abs(e40) < 0.012, e40
    assert abs(e60) < 0.004, e60
    assert abs(e60) < 0.45 * abs(e40), (e40, e60)


def test_staggered_lattice_error_does_not_follow_where_the_lattice_falls():
    """c = 0.64, throats of 5.6-6.0 spacings at S/dx = 58, 60 and 62: moving the spacing by
    a few per cent moves where the lattice crosses the throat's walls. On the staggered
    lattice (geometry.STAGGERED_OFFSET) the two walls' phase errors do not add, and these 6 ms
    runs measured +0.311, +0.342 and +0.353 % (spread 0.04 %); on the symmetric lattices
    +0.572, +0.735, +0.495 % (cell-centred, spread 0.24 %) and +0.636, +0.192, +0.048 %
    (nodes, spread 0.59 %). Bounds: spread under 0.15 % and each under 0.6 %; a symmetric
    lattice fails the first."""
    assert geometry.lattice_offset(SPHConfig(**NEW)) == geometry.STAGGERED_OFFSET
    errors = [_array_error(n, c=0.64, **NEW) for n in (58, 60, 62)]
    assert max(errors) - min(errors) < 0.0015, errors
    assert max(abs(e) for e in errors) < 0.006, errors


def test_lattice_pair_at_the_narrowest_fraction_converges():
    """c = 0.65, the issue's narrowest fraction (throats of 3.8 and 5.6 spacings at S/dx = 40
    and 60), on the lattice pair (``lattice_pair``: the mean of the lattices at dx/8 and
    3dx/8, which the steady-permeability preset runs). Measured (6 ms): +0.928 % at 40 and
    +0.400 % at 60, an observed order of 2.07. Bounds: 1.5 % at 40, 0.6 % at 60 (the
    measured plus half again), and the error at 60 under 0.544 of that at 40, i.e. an
    observed order of at least 1.5."""
    e40 = _array_error(40, c=0.65, lattice_pair=True, **NEW)
    e60 = _array_error(60, c=0.65, lattice_pair=True, **NEW)
    assert abs(e40) < 0.015, e40
    assert abs(e60) < 0.006, e60
    assert abs(e60) < (40 / 60) ** 1.5 * abs(e40), (e40, e60)


def test_finite_element_reference_matches_sangani_acrivos():
    """The validation reference itself, on a coarse mesh (n = 16, 1,275 unknowns): at
    c = 0.5 Sangani and Acrivos' F / (mu U) = 532.55 gives K / a^2 = 2 pi / 532.55 =
    0.0117983; the mesh-converged FE value is 0.01179834. Bound 1e-4 relative (the n = 16
    mesh is 1e-5 off the converged value). At c = 0.1 the dilute expansion is within 0.1 %."""
    pytest.importorskip("skfem")
    from validation.stokes_fe import permeability, sangani_acrivos_dilute

    r = permeability(0.5, 16)
    assert abs(r["K_a2"] / (2 * math.pi / 532.55) - 1) < 1e-4, r
    r = permeability(0.1, 16)
    assert abs(r["K_a2"] / sangani_acrivos_dilute(0.1) - 1) < 2e-3, r


def _deposit_lined_flux(n: int, rows: int, fit: bool) -> float:
    """Flux through a plane channel (``n`` spacings across) whose first ``rows`` fluid rows
    on both plates are deposits, after one H^2/nu (slowest mode's residual exp(-pi^2) ~
    5e-5), over the Poiseuille flux of the channel the deposits leave, ``H - 2 rows dx``
    (their surface half a spacing beyond their outer row)."""
    H = 1.0e-4
    cfg = SPHConfig(geometry="channel", channel_width=H, channel_length=H * 10 / 16,
                    dx=H / n, deposition=True, inject=False, t_end=1.0,
                    wall_condition="surface", density_diffusion="antuono",
                    integrator="verlet", fit_deposit_surfaces=fit)
    geom = build_geometry(cfg)
    st = State.initial(cfg, geom)
    dx = geom.dx
    st.kind[(st.kind == KIND_FLUID) & ((st.y < rows * dx) | (st.y > H - rows * dx))] = \
        KIND_DEPOSIT
    solver = Solver(cfg, geom, st)
    for _ in range(math.ceil(H * H / cfg.nu / solver.dt)):
        solver.step()
    fluid = st.kind == KIND_FLUID
    flux = float((st.vx[fluid] * st.mass[fluid] / st.rho[fluid]).sum()) / geom.Lx
    return flux / (cfg.g * (H - 2 * rows * dx) ** 3 / (12.0 * cfg.nu))


def test_deposit_surfaces_get_the_fitted_no_slip():
    """Deposits carry the fitted no-slip on a plane half a spacing before their nearest fluid
    (wall_fit.wall_fit_velocity). Measured on the lined channel: -0.73 % at 16 across and
    -0.13 % at 32 with one deposit row (observed order 2.5), -1.27 % with two rows at 16;
    deposits at rest (v = 0, the option off) give +20.6 % and +9.8 %: their no-slip sits near
    the deposit particles' centres, half a spacing into the deposit, and converges at first
    order. Bounds: 1.5 % at 16 across and 0.5 % at 32 (about twice the measured errors), the
    error falling by at least 2.5 times between them, and the deposits at rest worse than 8 %."""
    e16 = _deposit_lined_flux(16, 1, fit=True) - 1.0
    e32 = _deposit_lined_flux(32, 1, fit=True) - 1.0
    assert abs(e16) < 0.015 and abs(e32) < 0.005, (e16, e32)
    assert abs(e32) < abs(e16) / 2.5, (e16, e32)
    assert abs(_deposit_lined_flux(16, 2, fit=True) - 1.0) < 0.025
    assert _deposit_lined_flux(16, 1, fit=False) - 1.0 > 0.08
