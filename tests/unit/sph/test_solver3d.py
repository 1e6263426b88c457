"""The 3-D steady-permeability solver (issue 17): plane Poiseuille, Zick and Homsy's simple
cubic array, conservation, determinism, the rate drive and the configuration's checks.

Runs are small (at most ~8k particles, < 1000 steps) and use the matched sound speed with a
body force chosen for a Mach number ~0.01-0.02 (Reynolds number ~0.1: Stokes flow, so the
steady state is the Stokes solution of the discrete problem to O(Ma^2, Re^2)).
"""

import math

import numpy as np
import pytest

from worker.sph.kernel import KIND_FLUID
from worker.sph.solver3d import (
    Config3D,
    Solver3D,
    build_geometry,
    matched_sound_speed,
    zick_homsy_drag,
)
from worker.sph.sphere_array_drag import ZICK_HOMSY_SC

NU = 1.0e-6


def _poiseuille_config(n_across: int, **kw) -> Config3D:
    W = 1.2e-4
    dx = W / n_across
    c = 1.2 * NU / dx                       # the matched sound speed at h = 2.5 dx
    g = 0.02 * c * 8 * NU / W ** 2          # u_max = 0.02 c
    args = {"t_end": W ** 2 / NU, "sample_every": 20} | kw
    return Config3D(geometry="channel", channel_gap=W, dx=dx, g=g, **args)


def _poiseuille_errors(s: Solver3D) -> tuple[float, float, np.ndarray, np.ndarray]:
    """After a channel run: the largest velocity error against the parabola over ``u_max``,
    the flux error (the particles' volume-weighted velocity against the parabola at the same
    particles, so the lattice's quadrature error cancels), the parabola and the volumes."""
    st, cfg = s.state, s.cfg
    f = st.kind == KIND_FLUID
    W, g = cfg.channel_gap, cfg.g
    yy = st.y[f] - s.geom.y_bottom
    ua = g / (2 * NU) * yy * (W - yy)
    umax = g * W ** 2 / (8 * NU)
    vol = st.mass[f] / st.rho[f]
    return (float(np.abs(st.vx[f] - ua).max() / umax),
            float(np.sum(st.vx[f] * vol) / np.sum(ua * vol) - 1.0), ua, vol)


def test_plane_poiseuille_profile_and_flux():
    """12 spacings across, one viscous time W^2 / nu (the slowest mode has decayed to
    e^-pi^2 = 5e-5). Bound 2 % of u_max pointwise and on the flux (spec validation 2); the
    linear wall extrapolation's error at this resolution is ~0.8 % (2-D: 1.16 % at 10
    across), measured 0.77 % pointwise and 1.15 % on the flux (10 across: 1.11 and 1.65 %;
    16: 0.43 and 0.64 %, second order)."""
    cfg = _poiseuille_config(12)
    s = Solver3D(cfg)
    r = s.run()
    st = s.state
    f = st.kind == KIND_FLUID
    pointwise, flux, ua, vol = _poiseuille_errors(s)
    assert pointwise < 0.02
    assert abs(flux) < 0.02
    g = cfg.g
    umax = g * cfg.channel_gap ** 2 / (8 * NU)
    # the sampled K is the same flux over the box
    K_an = np.sum(ua * vol) / s.geom.volume * cfg.mu / (cfg.rho0 * g)
    assert r.K_final / K_an == pytest.approx(1.0, abs=0.02)
    # no cross-flow, no wrong-way flow
    assert np.abs(st.vy[f]).max() < 1e-3 * umax and np.abs(st.vz[f]).max() < 1e-3 * umax


def _sc_config(n: int, c_solid: float = 0.125, **kw) -> tuple[Config3D, float, float]:
    L = 1.0e-4
    dx = L / n
    a = (3 * c_solid / (4 * math.pi)) ** (1 / 3) * L
    K_ref = L ** 3 / (6 * math.pi * a * ZICK_HOMSY_SC[c_solid])
    c = 1.2 * NU / dx
    U = 0.005 * c                                        # superficial velocity: Ma_max ~ 0.01
    t_relax = K_ref / (NU * (1 - c_solid))               # viscous relaxation K / (nu phi)
    cfg = Config3D(geometry="sc", solid_fraction=c_solid, L=L, dx=dx, g=U * NU / K_ref,
                   t_end=20 * t_relax, sample_every=10, **kw)
    return cfg, a, t_relax


@pytest.fixture(scope="module")
def sc_runs():
    out = {}
    for n in (16, 20):
        cfg, a, t_relax = _sc_config(n, stop_when_steady=True, steady_tolerance=0.002)
        s = Solver3D(cfg)
        out[n] = (s, s.run(), a, t_relax)
    return out


def test_simple_cubic_against_zick_homsy(sc_runs):
    """Simple-cubic array at c = 0.125 (Zick and Homsy 1982: K = 4.292). Bound 5 % at
    L/dx = 20 (a = 6.2 dx; measured -3.1 %), and the error must shrink from L/dx = 16
    (a = 5.0 dx; measured -4.5 %). L/dx = 24 (not run here, 100 s) gave -1.85 %."""
    errs = {}
    for n, (s, r, a, t_relax) in sc_runs.items():
        assert r.steady, f"L/dx = {n} did not level off within {s.cfg.t_end / t_relax:.0f} K/(nu phi)"
        assert r.t[-1] < 15 * t_relax
        errs[n] = zick_homsy_drag(r.K_final, s.cfg.L, a) / ZICK_HOMSY_SC[0.125] - 1.0
        assert r.bhat_fallbacks == 0
        assert r.max_speed[-1] / s.c < 0.02
        assert r.max_density_error[-1] < 0.01
    assert abs(errs[20]) < 0.05
    assert abs(errs[20]) < abs(errs[16]) < 0.06


@pytest.mark.parametrize("lattice, coarse, fine, bound", [("bcc", 16, 20, 0.05),
                                                          ("fcc", 20, 28, 0.05)])
def test_body_and_face_centred_arrays_against_the_stokes_reference(lattice, coarse, fine, bound):
    """BCC and FCC at c = 0.2 against the drag of ``validation/stokes_sphere_arrays.py``
    (method of fundamental solutions, converged to 1e-7: BCC 7.041672, FCC 7.05318). Bound
    5 % at the finer resolution and the error must shrink from the coarser (measured, two
    threads: BCC -5.74 % at L/dx = 16 (a = 4.6 dx), -3.67 % at 20; FCC -5.62 % at 20
    (a = 4.6 dx), -3.74 % at 28; docs/sph3d.md has the tables to L/dx = 40)."""
    from validation.stokes_sphere_arrays import REFERENCE

    L, c_solid = 1.0e-4, 0.2
    reference = REFERENCE[(lattice, c_solid)]
    per_cell = {"bcc": 2, "fcc": 4}[lattice]
    a = (3 * c_solid / (4 * math.pi * per_cell)) ** (1 / 3) * L
    K_ref = L ** 3 / (6 * math.pi * a * reference * per_cell)
    t_relax = K_ref / (NU * (1 - c_solid))
    errs = {}
    for n in (coarse, fine):
        cfg = Config3D(geometry=lattice, solid_fraction=c_solid, L=L, dx=L / n, g=1.0,
                       t_end=1.0, sample_every=10, stop_when_steady=True, steady_tolerance=0.002)
        geom = build_geometry(cfg)
        c = matched_sound_speed(cfg, geom)
        cfg.g = min(0.005 * c * NU / K_ref, 0.003 * c * c / L)
        cfg.t_end = max(20 * t_relax, 30 * L / c)
        s = Solver3D(cfg, geom)
        r = s.run()
        assert r.steady, f"L/dx = {n} did not level off"
        assert r.max_density_error[-1] < 0.01 and r.bhat_fallbacks == 0
        errs[n] = zick_homsy_drag(r.K_final, L, a) / per_cell / reference - 1.0
    assert abs(errs[fine]) < bound, errs
    assert abs(errs[fine]) < abs(errs[coarse]), errs


def test_plane_poiseuille_with_the_fitted_wall_is_exact():
    """With ``wall_condition = "surface"`` a plate's wall carries the fit ``alpha d + b d^2``
    with ``b = -g / (2 nu)`` from the momentum balance, which is the parabola itself, so the
    discrete solution is Poiseuille's up to the start-up transient left after one viscous
    time (``exp(-pi^2) = 5e-5`` of ``u_max``). Bound 2e-4 of ``u_max`` pointwise and on the
    flux (measured 4.9e-5 to 5.1e-5 at 10, 12 and 16 across; the paper wall: 0.4-1.6 %)."""
    s = Solver3D(_poiseuille_config(10, wall_condition="surface"))
    s.run()
    pointwise, flux, _ua, _vol = _poiseuille_errors(s)
    assert pointwise < 2e-4
    assert abs(flux) < 2e-4


@pytest.mark.parametrize("lattice, c_solid, coarse, fine, bound", [
    ("sc", 0.125, 16, 20, 0.03), ("bcc", 0.4, 20, 24, 0.04)])
def test_fitted_wall_beats_the_paper_wall_on_cubic_arrays(lattice, c_solid, coarse, fine,
                                                         bound):
    """Against the Stokes reference (validation/stokes_sphere_arrays.py), the fitted wall's
    error must be within ``bound`` at the finer resolution, shrink from the coarser, and be
    below the paper wall's at both. Measured (docs/sph3d.md): SC c = 0.125 +3.93 % / +2.24 %
    at L/dx 16 / 20 (paper -4.51 / -3.10 %); BCC c = 0.4 +4.29 % / +2.79 % at 20 / 24 (paper
    -8.14 / -4.86 %)."""
    from validation.stokes_sphere_arrays import REFERENCE

    L = 1.0e-4
    reference = REFERENCE[(lattice, c_solid)]
    per_cell = {"sc": 1, "bcc": 2}[lattice]
    a = (3 * c_solid / (4 * math.pi * per_cell)) ** (1 / 3) * L
    K_ref = L ** 3 / (6 * math.pi * a * reference * per_cell)
    t_relax = K_ref / (NU * (1 - c_solid))
    errs: dict[tuple[str, int], float] = {}
    for wall in ("surface", "paper"):
        for n in (coarse, fine):
            cfg = Config3D(geometry=lattice, solid_fraction=c_solid, L=L, dx=L / n, g=1.0,
                           t_end=1.0, sample_every=10, stop_when_steady=True,
                           steady_tolerance=0.002, wall_condition=wall)
            geom = build_geometry(cfg)
            c = matched_sound_speed(cfg, geom)
            cfg.g = min(0.005 * c * NU / K_ref, 0.003 * c * c / L)
            cfg.t_end = max(20 * t_relax, 30 * L / c)
            r = Solver3D(cfg, geom).run()
            assert r.steady and r.max_density_error[-1] < 0.01
            errs[wall, n] = zick_homsy_drag(r.K_final, L, a) / per_cell / reference - 1.0
    assert abs(errs["surface", fine]) < bound, errs
    assert abs(errs["surface", fine]) < abs(errs["surface", coarse]), errs
    for n in (coarse, fine):
        assert abs(errs["surface", n]) < abs(errs["paper", n]), errs


def test_fitted_wall_is_refused_where_it_is_not_ready():
    """Deposition and random packs keep the paper wall for now: the error names the field."""
    with pytest.raises(ValueError, match="wall_condition.*deposition"):
        Config3D(wall_condition="surface", deposition=True).validate()
    with pytest.raises(ValueError, match="wall_condition.*random packs"):
        Config3D(geometry="random", wall_condition="surface").validate()
    with pytest.raises(ValueError, match="wall_condition must be one of"):
        Config3D(wall_condition="fitted").validate()


def test_conservation_no_particle_lost(sc_runs):
    """Mass per particle is fixed, so total mass is exact; the fluid-volume constraint keeps
    sum m / rho at the fluid's lattice volume (round-off: 1e-12 relative); no particle has
    left the box or entered a sphere deeper than a quarter spacing."""
    for s, r, _a, _t in sc_runs.values():
        st = s.state
        f = st.kind == KIND_FLUID
        assert f.sum() == s.geom.n_fluid and st.x.size == s.geom.n_total
        assert np.all(r.fluid_mass == r.fluid_mass[0])
        v = np.sum(st.mass[f] / st.rho[f])
        assert v == pytest.approx(s.geom.n_fluid * s.geom.dx ** 3, rel=1e-12)
        for arr, L in ((st.x, s.geom.Lx), (st.y, s.geom.Ly), (st.z, s.geom.Lz)):
            assert np.all(np.isfinite(arr)) and np.all((arr >= 0) & (arr < L))
        assert st.sd[f].min() > -0.25 * s.geom.dx


def test_random_pack_runs_stably():
    """A periodic random pack of 4 beads (porosity 0.45, near-contacts between beads), 16
    spacings a side, 300 steps (~200 viscous relaxation times of its pores): the body force
    is set by the compressibility bound g L / c^2 = 0.003 (the pores' pressure differences
    are ~rho0 g L, so the density varies by about that; a force set by a Mach number alone
    gave 20-170 % density errors and particles inside the beads in this pack). Checked:
    finite, positive flow that has nearly levelled (last-quarter spread < 1 %), density error
    below 1 %, no fluid particle more than a quarter spacing inside a bead."""
    cfg = Config3D(geometry="random", n_beads=4, r_min=7.5e-5, r_max=8.5e-5, porosity=0.45,
                   seed=1, spacings=16, t_end=1.0, sample_every=10)
    geom = build_geometry(cfg)
    cfg.g = 0.003 * matched_sound_speed(cfg, geom) ** 2 / geom.Lx
    s = Solver3D(cfg, geom)
    r = s.run(max_steps=300)
    assert np.all(np.isfinite(r.K)) and r.K_final > 0
    tail = r.K[3 * len(r.K) // 4:]
    assert np.ptp(tail) / tail.mean() < 0.01
    assert r.max_density_error[-1] < 0.01
    f = s.state.kind == KIND_FLUID
    assert s.state.sd[f].min() > -0.25 * geom.dx


def test_deterministic_rerun():
    """Two runs of the same configuration give bit-identical states (every kernel writes
    per-particle outputs; neighbour rows are in index order; sums are sequential)."""
    cfg, _a, _t = _sc_config(12)
    states = []
    for _ in range(2):
        s = Solver3D(cfg)
        s.run(max_steps=60)
        states.append(s.state)
    for name in ("x", "y", "z", "vx", "vy", "vz", "rho", "P"):
        np.testing.assert_array_equal(getattr(states[0], name), getattr(states[1], name))


def test_rate_drive_holds_the_superficial_velocity():
    """The constant-rate drive of drive.py, reused: the channel's superficial velocity is
    held at the target within 1 % and K agrees with the force-driven K within 1 % (the
    controller's residual error over two viscous times)."""
    force_cfg = _poiseuille_config(10)
    fs = Solver3D(force_cfg)
    fr = fs.run()
    U = fs.superficial_velocity()
    cfg = _poiseuille_config(10, drive="rate", U=U, t_end=2 * force_cfg.t_end)
    cfg.g = 0.5 * force_cfg.g                           # a poor first guess
    s = Solver3D(cfg)
    r = s.run()
    assert s.superficial_velocity() / U == pytest.approx(1.0, abs=0.01)
    assert r.K_final / fr.K_final == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("field, value", [("geometry", "hcp"), ("solid_fraction", 0.8),
                                          ("dx", 0.0), ("h_factor", 1.0), ("drive", "pump"),
                                          ("c", -1.0), ("density_diffusion", "none"),
                                          ("sample_every", 0), ("steady_window", 0.0),
                                          ("wall_iterations", 0), ("mu", 0.0)])
def test_config_validation_names_the_field(field, value):
    cfg = Config3D(**{field: value})
    with pytest.raises(ValueError, match=field):
        cfg.validate()


def test_rate_drive_needs_a_target():
    with pytest.raises(ValueError, match="U"):
        Config3D(drive="rate").validate()
