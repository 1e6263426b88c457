"""Deposition and re-entrainment in the 3-D solver (the 2-D scheme, "paper" walls, docs/sph3d.md
"Deposition in 3-D"): the steady path unchanged, the three-condition rule with all three
velocity components, a coarse constant-rate deposition run in a simple-cubic cell,
re-entrainment, and a deposit-lined plane channel against Poiseuille in the reduced gap.

All runs are coarse (<= 1,800 particles) and take well under 30 s on one thread once the
kernels are compiled (numba's cache).
"""

import math

import numba
import numpy as np
import pytest

from worker.sph.deposition import deposition_rule_mask_3d, nearest_solid_3d
from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID, KIND_WALL
from worker.sph.neighbours import NeighbourList3D
from worker.sph.solver3d import (
    Config3D,
    Solver3D,
    State3D,
    build_geometry,
    matched_sound_speed,
)
from worker.sph.sphere_array_drag import ZICK_HOMSY_SC

NU = 1.0e-6
#: K of the 12-spacing simple-cubic run of :func:`_sc_steady_config` at steps 10, 20, ...,
#: 100, recorded on main (cc5c837) before deposition was added to the 3-D solver. Equal to the
#: last bit on the CPU that recorded them; on another the reassociated pair sums
#: (``fluid3d.FAST_SUMS``) may be split across SIMD lanes of another width, which moves them
#: by an ulp or two (measured: 1.5e-16 relative on an AVX-512 machine).
K_MAIN_HEX = ["0x1.12c99d426f539p-33", "0x1.ca0c9946f7d87p-33", "0x1.2283c13e9fb7bp-32",
              "0x1.4f3bf51467f8ep-32", "0x1.72030ddbc2de6p-32", "0x1.8c9bfbfc71b58p-32",
              "0x1.9fcb890b8290ap-32", "0x1.ad6dff3ce6a49p-32", "0x1.b786ca08319d5p-32",
              "0x1.bf32724ee5fc0p-32"]


@pytest.fixture(autouse=True)
def one_thread():
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def _sc_k_ref(L: float, c_solid: float = 0.125) -> tuple[float, float]:
    a = (3 * c_solid / (4 * math.pi)) ** (1 / 3) * L
    return a, L ** 3 / (6 * math.pi * a * ZICK_HOMSY_SC[c_solid])


def _sc_steady_config(**kw) -> Config3D:
    """test_solver3d's simple-cubic case at 12 spacings (Ma ~ 0.01, force drive)."""
    L = 1.0e-4
    dx = L / 12
    _a, K_ref = _sc_k_ref(L)
    U = 0.005 * 1.2 * NU / dx
    return Config3D(geometry="sc", solid_fraction=0.125, L=L, dx=dx, g=U * NU / K_ref,
                    t_end=1.0, sample_every=10, **kw)


def test_deposition_off_leaves_the_steady_run_unchanged():
    """Deposition off (the 3-D default): the K series is the one main computed before the
    change, within 1e-12 relative (the round-off of the sums' order on another CPU; a change
    of the scheme's arithmetic moves K by orders of magnitude more than round-off). The
    concentration, the deposit pass and the rules are not entered: C stays zero and no
    particle changes kind."""
    s = Solver3D(_sc_steady_config())
    r = s.run(max_steps=100)
    expected = np.array([float.fromhex(v) for v in K_MAIN_HEX])
    np.testing.assert_allclose(r.K, expected, rtol=1e-12, atol=0.0)
    assert not s.cfg.deposition and not s.injecting
    assert np.all(s.state.C == 0.0) and np.all(s.state.changed_at == -1)
    assert np.all(r.deposits == 0)
    np.testing.assert_array_equal(r.t, np.arange(10, 101, 10) * s.dt)   # = time, no spin-up


def test_rule_needs_all_three_conditions_and_the_z_speed():
    """A hand-made state on the plane channel (12 across): fluid particles get C, velocity
    and positions by hand; exactly those with ``C > C_cr``, a wall or deposit closer than
    the capture distance and ``|v| < V_cr`` over all three components deposit. Checked
    against a brute-force evaluation of the three conditions, and a particle slow in x and
    y but fast in z does not deposit."""
    cfg = Config3D(geometry="channel", channel_gap=1.2e-4, spacings=12)
    g = build_geometry(cfg)
    st = State3D.initial(cfg, g)
    n = g.n_total
    rng = np.random.default_rng(3)
    C_in, C_cr, V_cr = 1.0, 0.5, 1.0e-3
    st.C[:] = rng.choice([0.2, 0.8], n)
    st.vx[:], st.vy[:], st.vz[:] = (rng.uniform(-1.0e-3, 1.0e-3, n) for _ in range(3))
    st.kind[(st.kind == KIND_FLUID) & (rng.random(n) < 0.05)] = KIND_DEPOSIT   # a few
    fast_z = np.flatnonzero((st.kind == KIND_FLUID) & (g.sd < 0.5 * g.dx))[:3]
    st.C[fast_z] = 0.8
    st.vx[fast_z] = 1.0e-4
    st.vy[fast_z] = 1.0e-4
    st.vz[fast_z] = 0.9e-3          # |v_xy| << V_cr, |v| ~ 0.91e-3 ... still below
    st.vz[fast_z[1:]] = 1.5e-3      # two of them above V_cr through v_z alone
    nl = NeighbourList3D(g.Lx, g.Ly, g.Lz, g.h, 0.1 * g.h)
    nl.build(st.x, st.y, st.z)
    capture = g.h
    dmin = np.empty(n)
    nearest_solid_3d(st.x, st.y, st.z, st.kind, st.C, C_cr, nl.ptr, nl.idx, g.Lx, g.Ly, g.Lz,
                     capture, dmin)
    mask = deposition_rule_mask_3d(st.kind, st.vx, st.vy, st.vz, st.C, dmin, C_cr, V_cr,
                                   capture)
    # brute force: distance to the nearest solid, minimum image
    solid = st.kind != KIND_FLUID
    P = np.stack([st.x, st.y, st.z], axis=1)
    box = np.array([g.Lx, g.Ly, g.Lz])
    expect = np.zeros(n, bool)
    for i in np.flatnonzero(st.kind == KIND_FLUID):
        d = P[solid] - P[i]
        d -= box * np.round(d / box)
        near = np.sqrt((d * d).sum(axis=1)).min() < capture
        speed = math.sqrt(st.vx[i] ** 2 + st.vy[i] ** 2 + st.vz[i] ** 2)
        expect[i] = st.C[i] > C_cr and near and speed < V_cr
    np.testing.assert_array_equal(mask, expect)
    assert 20 < mask.sum() < (st.kind == KIND_FLUID).sum() // 2
    assert mask[fast_z[0]] and not mask[fast_z[1]] and not mask[fast_z[2]]
    # each condition alone is necessary: a particle that passes loses it when any one fails
    i = np.flatnonzero(mask)[0]
    for field, value in (("C", 0.3 * C_in), ("vz", 2 * V_cr)):
        arr = getattr(st, field)
        keep = arr[i]
        arr[i] = value
        nearest_solid_3d(st.x, st.y, st.z, st.kind, st.C, C_cr, nl.ptr, nl.idx, g.Lx, g.Ly,
                         g.Lz, capture, dmin)
        assert not deposition_rule_mask_3d(st.kind, st.vx, st.vy, st.vz, st.C, dmin, C_cr,
                                           V_cr, capture)[i]
        arr[i] = keep
    far = np.flatnonzero((st.kind == KIND_FLUID) & (g.sd > 2 * g.h))
    st.C[far] = 0.8
    st.vx[far] = st.vy[far] = st.vz[far] = 0.0
    nearest_solid_3d(st.x, st.y, st.z, st.kind, st.C, C_cr, nl.ptr, nl.idx, g.Lx, g.Ly, g.Lz,
                     capture, dmin)
    mask = deposition_rule_mask_3d(st.kind, st.vx, st.vy, st.vz, st.C, dmin, C_cr, V_cr,
                                   capture)
    assert not (mask[far] & np.isinf(dmin[far])).any()
    np.testing.assert_array_equal(mask[far], np.isfinite(dmin[far]) & (dmin[far] < capture))


def _sc_deposition_solver(n: int = 12, vr: float = 0.5, ma: float = 0.02,
                          spinup_steps: int = 300, **kw) -> tuple[Solver3D, float]:
    """Simple-cubic cell (c = 0.125), ``n`` spacings a side, held at a superficial velocity
    ``U = ma c`` (the matched sound speed at the pair viscosity) with ``V_cr = vr U``; the
    flow is spun up for ``spinup_steps`` before injection. Returns the solver and K_ref
    (Zick and Homsy)."""
    L = 1.0e-4
    _a, K_ref = _sc_k_ref(L)
    cfg = Config3D(geometry="sc", solid_fraction=0.125, L=L, spacings=n, drive="rate", U=1.0,
                   deposition=True, sample_every=50, t_end=1.0, **kw)
    geom = build_geometry(cfg)
    c = matched_sound_speed(cfg, geom)
    cfg.U = ma * c
    cfg.g = cfg.U * NU / K_ref
    cfg.V_cr = vr * cfg.U
    probe = Solver3D(cfg, geom)
    cfg.spinup_time = spinup_steps * probe.dt
    return Solver3D(cfg, geom), K_ref


def test_coarse_constant_rate_deposition_in_a_simple_cubic_cell():
    """12 spacings a side (1,720 particles, 1,520 fluid), U = 0.02 c (peak Mach 0.044),
    V_cr / U = 0.5, C_cr / C_in = 0.5, capture at h, re-entrainment off; 300 steps of
    spin-up, then 1,500 of injection (0.85 flow-through times L phi / U).

    Measured (one thread, 20 s): K_final / K_init = 0.822 with 60 deposits, none enclosed
    or sealed (K falls on a ramp from the first capture, 120 steps after the front enters:
    0.98, 0.96, 0.94, ...; no burst), the superficial velocity within 2.0 % of the target
    after injection starts, the density error at most 2.1 % (1.7 % before any deposit:
    the flow itself at this Mach number), every deposit within 1.22 h of a sphere (by its
    analytic distance) and carrying C > C_cr. Bounds: 0.5 < K_final / K_init < 0.9 (the
    spread of reruns is nil, the bound leaves room for another CPU's last bits to tip a
    capture), U within 4 %, density error < 3 %, deposits within 2 h of a sphere."""
    s, K_ref = _sc_deposition_solver()
    rows = []
    for _ in range(s.spinup_steps + 1500):
        g_applied = s.drive.g
        s.step()
        if s.state.step % 50 == 0:
            rows.append(s.sample(g_applied))
    st = s.state
    t = np.array([r["t"] for r in rows])
    K = np.array([r["K"] for r in rows])
    deps = np.array([r["deposits"] for r in rows])
    pre = t <= 0.0
    assert pre.sum() == 6 and np.all(deps[pre] == 0) and s.injecting
    K_init = K[pre][-1]
    assert K_init / K_ref == pytest.approx(1.07, abs=0.05)    # the coarse cell's own K
    ratio = K[-1] / K_init
    assert 0.5 < ratio < 0.9, ratio
    assert deps[-1] == s.n_deposits == (st.kind == KIND_DEPOSIT).sum() > 20
    assert s.deposits_made >= s.n_deposits and s.deposits_released == 0
    assert np.all(K[~pre] <= 1.01 * K_init)       # no sample after injection above K_init
    U = np.array([r["U"] for r in rows])
    assert np.abs(U[~pre] / s.cfg.U - 1.0).max() < 0.04
    assert max(r["max_density_error"] for r in rows) < 0.03
    dep = st.kind == KIND_DEPOSIT
    assert st.sd[dep].max() < 2.0 * s.h                # on the sphere, not in the pore
    assert np.mean(st.C[dep] > s.cfg.C_cr) > 0.9     # (enclosed fluid may join below C_cr)
    assert np.all(st.C[st.kind == KIND_WALL] == 0.0)
    assert 0.5 < rows[-1]["mean_C"] <= 1.0


def _lined_channel(n: int = 12, **kw) -> Solver3D:
    """A plane channel ``n`` spacings across whose first fluid row on each plate is laid as
    deposits (at rest), driven by a constant force for ``u_max = 0.02 c``."""
    W = 1.2e-4
    args = {"inject": False, "t_end": W ** 2 / NU, "sample_every": 50} | kw
    cfg = Config3D(geometry="channel", channel_gap=W, spacings=n, deposition=True, **args)
    geom = build_geometry(cfg)
    c = matched_sound_speed(cfg, geom)
    cfg.g = 0.02 * c * 8 * NU / W ** 2
    st = State3D.initial(cfg, geom)
    st.kind[(st.kind == KIND_FLUID) & (geom.sd < geom.dx)] = KIND_DEPOSIT
    return Solver3D(cfg, geom, st)


def test_deposit_lined_channel_is_poiseuille_in_the_reduced_gap():
    """12 spacings across, one deposit row on each plate (the first fluid row), one viscous
    time W^2 / nu (1,048 steps, 1,296 particles, 5 s). Deposits at rest carry their own
    velocity (zero) in the "paper" condition, so the no-slip sits near the deposit
    particles' centres, half a spacing from the plates: the reduced gap is ``W - dx``
    (2-D, the same lining at 16 across: +20.6 % over Poiseuille in ``W - 2 dx``, i.e. -2 %
    in ``W - dx``). Measured: the flux is -2.8 % of Poiseuille in ``W - dx`` (+27.7 % in
    ``W - 2 dx``), the profile within 2.0 % of its u_max pointwise, the flow rate 0.743 of
    the bare gap's (Poiseuille in ``W - dx``: 0.770). Bounds 4 % on the flux and pointwise;
    the lined flow rate below 0.8 of the bare gap's."""
    s = _lined_channel()
    s.run()
    st, g = s.state, s.geom
    f = st.kind == KIND_FLUID
    W, dx, gx = g.gap, g.dx, s.cfg.g
    Wr = W - dx
    yy = st.y[f] - (g.y_bottom + 0.5 * dx)
    ua = gx / (2 * NU) * yy * (Wr - yy)
    umax = gx * Wr ** 2 / (8 * NU)
    vol = st.mass[f] / st.rho[f]
    flux = np.sum(st.vx[f] * vol) / np.sum(ua * vol)
    assert flux == pytest.approx(1.0, abs=0.04), flux
    assert np.abs(st.vx[f] - ua).max() / umax < 0.04
    dep = st.kind == KIND_DEPOSIT
    assert dep.sum() == 2 * (g.Lx / dx) * (g.Lz / dx) and np.all(st.vx[dep] == 0.0)
    q = np.sum(st.vx[f] * vol) / (g.Lx * g.Lz)            # flow rate per unit depth
    assert q < 0.8 * gx * W ** 3 / (12 * NU)                # bare gap: Poiseuille's


def test_reentrainment_releases_deposits_when_v_release_is_low():
    """The lined channel, the flow spun up for 0.4 W^2 / nu (420 steps: the rules are off),
    then 100 steps with re-entrainment on, no capture (``V_cr = 0``) and no minimum age.
    With ``V_release`` a tenth of the mean fluid speed, the lining's deposits (fluid share
    0.253, just above ``release_exposure`` 0.25 on this lattice; the surrounding fluid at
    0.44 of the mean speed) are released into the flow with that fluid's velocity; with
    ``V_release`` above every fluid speed none is. Measured: all 162 released at the first
    application, the flow then that of the bare channel (K up 2.8 times within 100 steps,
    density error 2e-6)."""
    W = 1.2e-4
    spin = 0.4 * W ** 2 / NU
    probe = _lined_channel(spinup_time=spin)
    n_spin = probe.spinup_steps
    for _ in range(n_spin):
        probe.step()
    u_mean = float(np.abs(probe.state.vx[probe.state.kind == KIND_FLUID]).mean())
    u_max = probe.sample()["max_speed"]
    n0 = probe.n_deposits
    low = _lined_channel(spinup_time=spin, reentrainment=True, V_cr=0.0,
                         V_release=0.1 * u_mean, deposit_min_age=0.0, recapture_delay=0.0,
                         inject=True)
    r = low.run(max_steps=n_spin + 100)
    assert low.deposits_released > 0.5 * n0, (low.deposits_released, n0)
    assert low.n_deposits == n0 - low.deposits_released + low.deposits_made
    assert low.deposits_made == 0
    assert np.all(np.isfinite(r.K)) and r.max_density_error.max() < 0.01
    assert r.deposits[0] == n0 and r.deposits[-1] == low.n_deposits
    high = _lined_channel(spinup_time=spin, reentrainment=True, V_cr=0.0,
                          V_release=2.0 * u_max, deposit_min_age=0.0, inject=True)
    high.run(max_steps=n_spin + 100)
    assert high.deposits_released == 0 and high.n_deposits == n0


@pytest.mark.parametrize("field, value", [("deposit_pair_viscosity", "geometric"),
                                          ("capture_factor", 1.5), ("enclosed_share", 0.6),
                                          ("deposition_every", 0), ("Dc", -1.0),
                                          ("capture_time", 0.0), ("spinup_time", -1.0),
                                          ("V_release", 1e-9), ("release_exposure", 2.0)])
def test_config3d_validates_the_deposition_fields(field, value):
    cfg = Config3D(**{field: value})
    with pytest.raises(ValueError, match=field):
        cfg.validate()


def test_deposition_sets_the_step_at_the_pair_viscosity():
    """As ``SPHConfig.time_step_limits``: with deposition on the viscous limit is at the
    fluid-deposit pair viscosity (harmonic: 2 k / (1 + k) = 1.82 mu), and the matched sound
    speed follows it."""
    off = Config3D(geometry="channel", spacings=12)
    on = Config3D(geometry="channel", spacings=12, deposition=True)
    geom = build_geometry(off)
    assert matched_sound_speed(on, geom) / matched_sound_speed(off, geom) == \
        pytest.approx(20 / 11)
    s_off, s_on = Solver3D(off, geom), Solver3D(on, geom)
    assert s_off.dt / s_on.dt == pytest.approx(20 / 11)


def _jittered_lattice(n_side: int = 12, h: float = 2.5):
    rng = np.random.default_rng(5)
    g = np.arange(n_side) + 0.5
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    x, y, z = (np.mod(a.ravel() + rng.uniform(-0.2, 0.2, n_side ** 3), n_side)
               for a in (X, Y, Z))
    L = float(n_side)
    nl = NeighbourList3D(L, L, L, h, 0.1 * h)
    nl.build(x, y, z)
    vol = 1.0 + 0.1 * rng.uniform(-1, 1, x.size)
    interior = ((np.abs(x - L / 2) < L / 2 - h) & (np.abs(y - L / 2) < L / 2 - h)
                & (np.abs(z - L / 2) < L / 2 - h))
    return x, y, z, L, h, nl, vol, interior


def _fluid_pass(lat, u, kind, C, mu_dep=1.0, Dc=0.0, conc=False):
    """fluid_pass_3d on the lattice, solids carrying the velocity ``u`` (as v_w)."""
    from worker.sph.fluid3d import GRADS_COLUMNS, fluid_pass_3d, pair_pass_3d
    x, y, z, L, h, nl, vol, _ = lat
    n = x.size
    out = {k: np.zeros(n) for k in ("ax", "ay", "az", "drho", "dC")}
    uc = [np.ascontiguousarray(u[:, k]) for k in range(3)]
    pair_s = np.zeros(nl.idx.size)
    gradrho = np.zeros((n, 3))
    rho = np.ones(n)
    pair_pass_3d(x, y, z, rho, vol, kind, nl.ptr, nl.idx, L, L, L, h, False, gradrho, pair_s)
    fluid_pass_3d(x, y, z, *uc, rho, vol, kind, *uc, nl.ptr, nl.idx, pair_s, L, L, L, h, 1.0,
                  1.0, 0.0, 0.0, 0.0, 0.0, gradrho, out["ax"], out["ay"], out["az"],
                  out["drho"], np.zeros((n, GRADS_COLUMNS)), np.zeros((n, 6)),
                  np.zeros(n, np.int64), mu_dep, C, Dc, out["dC"], conc)
    return out


def test_concentration_diffusion_is_the_consistent_laplacian():
    """``dC/dt = Dc <lap C>`` of the fluid pass: exact for a quadratic C on a jittered
    lattice with unequal volumes (particles whose supports do not wrap), ``lap C = 12`` for
    ``C = x^2 + 2 y^2 + 3 z^2``; ``conc`` off leaves ``dC`` alone and the rest unchanged."""
    lat = _jittered_lattice()
    x, y, z, *_r, interior = lat
    n = x.size
    kind = np.zeros(n, np.int8)
    C = x ** 2 + 2 * y ** 2 + 3 * z ** 2
    u = np.column_stack([np.sin(y), np.cos(z), np.sin(x)])
    on = _fluid_pass(lat, u, kind, C, Dc=0.5, conc=True)
    np.testing.assert_allclose(on["dC"][interior], 0.5 * 12.0, rtol=1e-9)
    off = _fluid_pass(lat, u, kind, C, Dc=0.5, conc=False)
    assert np.all(off["dC"] == 0.0)
    for k in ("ax", "ay", "az", "drho"):
        np.testing.assert_array_equal(on[k], off[k])


def test_deposit_pairs_carry_the_pair_viscosity():
    """A fluid particle whose every neighbour is a deposit (carrying the same velocities)
    has ``mu_dep`` times the viscous acceleration it has among fluid (the S and P
    correction sums scale, Bhat does not); with ``mu_dep = 1`` deposits and fluid give the
    same acceleration to the last bit; a deposit carries no flux of C."""
    lat = _jittered_lattice()
    x, y, z, L, h, nl, vol, interior = lat
    n = x.size
    u = np.column_stack([x ** 2 + y * z, y ** 2 - x * z, 0.5 * z ** 2 + x * y])
    C = x ** 2
    fluid = np.zeros(n, np.int8)
    i = int(np.flatnonzero(interior)[len(np.flatnonzero(interior)) // 2])
    dep = np.full(n, KIND_DEPOSIT, np.int8)
    dep[i] = KIND_FLUID
    ref = _fluid_pass(lat, u, fluid, C)
    same = _fluid_pass(lat, u, dep, C, mu_dep=1.0)
    for k in ("ax", "ay", "az"):
        assert same[k][i] == ref[k][i]
    m = 20.0 / 11.0
    scaled = _fluid_pass(lat, u, dep, C, mu_dep=m, Dc=1.0, conc=True)
    for k in ("ax", "ay", "az"):
        assert scaled[k][i] == pytest.approx(m * ref[k][i], rel=1e-12)
    assert scaled["dC"][i] == 0.0        # all neighbours solid: C_j = C_i


def test_sealed_pocket_and_enclosed_fluid_3d():
    """A plane channel (12 across) with a closed deposit shell (a cube 7 spacings a side,
    walls one spacing thick) in its middle: the 27 fluid particles inside are cut off from
    the flow along x and flagged; the fluid outside, which wraps across x, is not. A single
    fluid particle buried in a deposit block is enclosed fluid; fluid beside a plane
    deposit face is not."""
    from worker.sph.deposition import enclosed_fluid_3d, sealed_pockets_3d
    cfg = Config3D(geometry="channel", channel_gap=1.2e-4, spacings=12)
    g = build_geometry(cfg)
    st = State3D.initial(cfg, g)
    dx = g.dx
    ix, iy, iz = (np.floor(a / dx).astype(int) for a in (st.x, st.y, st.z))
    cx, cy, cz = int(g.Lx / dx) // 2, int(round((g.y_bottom + 0.5 * g.gap) / dx)), \
        int(g.Lz / dx) // 2
    dist = np.maximum(np.maximum(abs(ix - cx), abs(iy - cy)), abs(iz - cz))
    fluid = st.kind == KIND_FLUID
    st.kind[fluid & (dist == 3) | fluid & (dist == 2)] = KIND_DEPOSIT
    inside = fluid & (dist <= 1)
    assert inside.sum() == 27
    nl = NeighbourList3D(g.Lx, g.Ly, g.Lz, g.h, 0.1 * g.h)
    nl.build(st.x, st.y, st.z)
    flag = np.zeros(g.n_total, np.bool_)
    count = sealed_pockets_3d(st.x, st.y, st.z, st.kind, nl.ptr, nl.idx, g.Lx, g.Ly, g.Lz,
                              1.5 * dx, flag)
    assert count == 27
    np.testing.assert_array_equal(flag, inside)
    # enclosed: a single fluid particle in a deposit block (the shell filled up to it)
    # sees almost no fluid; fluid beside the block's plane faces keeps a share above 0.3
    st.kind[fluid & (dist == 1)] = KIND_DEPOSIT
    vol = st.mass / st.rho
    enc = np.zeros(g.n_total, np.bool_)
    enclosed_fluid_3d(st.x, st.y, st.z, vol, st.kind, nl.ptr, nl.idx, g.Lx, g.Ly, g.Lz, g.h,
                      0.3, enc)
    centre = fluid & (dist == 0)
    assert centre.sum() == 1 and enc[centre].all()
    face = fluid & (dist == 4) & (iy == cy) & (iz == cz)
    assert face.sum() == 2 and not enc[face].any()
    assert enc.sum() == 1


def test_attachment_kinetics_and_hysteresis_in_the_3d_rule():
    """``p_capture`` < 1: about that fraction of qualifying particles is captured per
    application (the 2-D hash of particle and step); a particle released ``recapture_steps``
    ago or less is not captured; ``relax_new_deposits_3d`` ramps all three components."""
    from worker.sph.deposition import deposition_candidates_3d, relax_new_deposits_3d
    n = 20000
    kind = np.zeros(n, np.int8)
    v = np.zeros(n)
    C = np.ones(n)
    dmin = np.zeros(n)
    changed = np.full(n, -1, np.int64)
    flag = np.zeros(n, np.bool_)
    deposition_candidates_3d(kind, v, v, v, C, dmin, 0.5, 1.0, 1.0, changed, 7, 0, flag, 0.3)
    assert flag.mean() == pytest.approx(0.3, abs=0.015)
    changed[:] = 5
    deposition_candidates_3d(kind, v, v, v, C, dmin, 0.5, 1.0, 1.0, changed, 7, 3, flag, 1.0)
    assert not flag.any()
    deposition_candidates_3d(kind, v, v, v, C, dmin, 0.5, 1.0, 1.0, changed, 8, 3, flag, 1.0)
    assert flag.all()
    kd = np.full(3, KIND_DEPOSIT, np.int8)
    vx, vy, vz = np.ones(3), 2 * np.ones(3), 3 * np.ones(3)
    at = np.array([10, 10, 10], np.int64)
    for step in range(11, 15):
        relax_new_deposits_3d(kd, vx, vy, vz, at, step, 4)
        f = max(0.0, 1.0 - (step - 10) / 4)
        np.testing.assert_allclose([vx[0], vy[0], vz[0]], [f, 2 * f, 3 * f], atol=1e-15)
