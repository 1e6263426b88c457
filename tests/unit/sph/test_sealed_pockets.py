"""Fluid cut off from every flow path joins the deposit (``deposition.sealed_pockets``).

A periodic lattice of spacing 1 in a 20 x 20 box, solid (wall) by default, with fluid laid
out by each test: the rule must keep a band that closes on itself across the periodic x
boundary and flag every fluid set that does not, whatever its shape or size.
"""

from __future__ import annotations

import numpy as np

from worker.sph.deposition import sealed_pockets
from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID, KIND_WALL

N = 20


def lattice(fluid: np.ndarray, deposit: np.ndarray | None = None):
    """Particles at the cell centres of an N x N periodic box; brute-force neighbour list
    (all pairs closer than 2.5, as the kernel support of h = 2.5 dx)."""
    jj, ii = np.meshgrid(np.arange(N), np.arange(N), indexing="ij")
    x, y = ii.ravel() + 0.5, jj.ravel() + 0.5
    kind = np.full(x.size, KIND_WALL, np.int8)
    kind[fluid.ravel()] = KIND_FLUID
    if deposit is not None:
        kind[deposit.ravel()] = KIND_DEPOSIT
    rx = (x[:, None] - x[None, :] + N / 2) % N - N / 2
    ry = (y[:, None] - y[None, :] + N / 2) % N - N / 2
    near = (rx ** 2 + ry ** 2 < 2.5 ** 2) & ~np.eye(x.size, dtype=bool)
    ptr = np.concatenate([[0], np.cumsum(near.sum(axis=1))]).astype(np.int64)
    idx = np.nonzero(near)[1].astype(np.int64)
    return x, y, kind, ptr, idx


def flagged(fluid, deposit=None) -> np.ndarray:
    x, y, kind, ptr, idx = lattice(fluid, deposit)
    flag = np.zeros(x.size, np.bool_)
    count = sealed_pockets(x, y, kind, ptr, idx, float(N), float(N), 1.5, flag)
    assert count == flag.sum()
    return flag.reshape(N, N)


def test_a_band_along_x_is_kept_and_a_sealed_pore_is_flagged():
    fluid = np.zeros((N, N), bool)
    fluid[0:4, :] = True                       # the flow band, closed across x = 0 / N
    fluid[9:13, 6:12] = True                   # a pore ...
    deposit = np.zeros((N, N), bool)
    deposit[8, 5:13] = deposit[13, 5:13] = True
    deposit[8:14, 5] = deposit[8:14, 12] = True  # ... sealed by a deposit ring
    f = flagged(fluid, deposit)
    assert f[9:13, 6:12].all()
    assert not f[0:4, :].any()
    assert f.sum() == 4 * 6


def test_a_pore_joined_to_the_band_by_one_file_of_fluid_is_kept():
    fluid = np.zeros((N, N), bool)
    fluid[0:4, :] = True
    fluid[9:13, 6:12] = True
    fluid[4:9, 8] = True                       # a one-particle-wide connection
    assert not flagged(fluid).any()


def test_diagonal_neighbours_connect_and_two_spacings_do_not():
    fluid = np.zeros((N, N), bool)
    fluid[0:4, :] = True
    fluid[6, 6] = fluid[5, 5] = fluid[4, 4] = True    # diagonal chain (1.41 < 1.5): joined
    fluid[10, 10] = True                               # two spacings from anything: sealed
    f = flagged(fluid)
    assert not f[4, 4] and not f[5, 5] and not f[6, 6]
    assert f[10, 10] and f.sum() == 1


def test_a_set_that_closes_only_across_y_is_no_flow_path_along_x():
    # (on the periodic box any loop across x meets any loop across y, so such a set is
    # alone: with nothing closing across x, nothing carries flow and nothing is flagged)
    fluid = np.zeros((N, N), bool)
    fluid[:, 9:12] = True
    x, y, kind, ptr, idx = lattice(fluid)
    flag = np.zeros(x.size, np.bool_)
    assert sealed_pockets(x, y, kind, ptr, idx, float(N), float(N), 1.5, flag) == 0
    assert sealed_pockets(y, x, kind, ptr, idx, float(N), float(N), 1.5, flag) == 0


def test_nothing_is_flagged_when_no_set_carries_flow():
    fluid = np.zeros((N, N), bool)
    fluid[0:4, 0:15] = True                    # the band is blocked: no set closes across x
    fluid[9:13, 6:12] = True
    assert not flagged(fluid).any()


def test_the_solver_joins_a_sealed_pocket_at_its_check_steps():
    """In a run: fluid ringed by deposits joins them at the next sealed-pore check (every
    SEAL_CHECK_EVERY applications of the rules), not at an application in between."""
    from worker.sph.config import SPHConfig
    from worker.sph.geometry import build_geometry
    from worker.sph.integrator import SEAL_CHECK_EVERY, Solver, State

    cfg = SPHConfig(geometry="channel", channel_width=1e-4, dx=1e-4 / 20, deposition=True,
                    inject=True, C_cr_ratio=2.0, deposition_every=2)   # C_cr > C: no captures
    geom = build_geometry(cfg)
    state = State.initial(cfg, geom)
    solver = Solver(cfg, geom, state)
    fluid = state.kind == KIND_FLUID
    cx, cy = 0.5 * geom.Lx, 0.5 * cfg.channel_width
    r = np.hypot(state.x - cx, state.y - cy)
    ring = fluid & (r >= 3 * geom.dx) & (r < 6 * geom.dx)
    inside = fluid & (r < 3 * geom.dx)
    state.kind[ring] = KIND_DEPOSIT
    solver.deposits_made = int(ring.sum())
    period = SEAL_CHECK_EVERY * cfg.deposition_every
    state.step = period + cfg.deposition_every          # an application between checks
    solver._deposit()
    assert (state.kind[inside] == KIND_FLUID).all()
    state.step = 2 * period                             # a check
    solver._deposit()
    assert (state.kind[inside] == KIND_DEPOSIT).all() and inside.sum() > 20
    assert solver.deposits_sealed == inside.sum()
    assert (state.kind[fluid & ~ring & ~inside] == KIND_FLUID).all()
