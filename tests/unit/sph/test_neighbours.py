import numpy as np

from worker.sph.neighbours import NeighbourList

from .conftest import jittered_lattice


def _brute(x, y, L, rc):
    dx = x[:, None] - x[None, :]
    dy = y[:, None] - y[None, :]
    dx -= L * np.round(dx / L)
    dy -= L * np.round(dy / L)
    d2 = dx * dx + dy * dy
    np.fill_diagonal(d2, np.inf)
    return [np.flatnonzero(row < rc * rc) for row in d2]


def test_cell_list_matches_brute_force_with_periodic_images():
    x, y, L = jittered_lattice(16, jitter=0.4, seed=3)
    h = 2.5
    nl = NeighbourList(L, L, h, 0.25)
    nl.build(x, y)
    ref = _brute(x, y, L, h + 0.25)
    for i in range(x.size):
        row = nl.idx[nl.ptr[i]:nl.ptr[i + 1]]
        assert np.array_equal(row, ref[i])          # same set, ascending (canonical) order
    # particles near the edges do have neighbours across the periodic boundary
    corner = int(np.argmin(x + y))
    row = nl.idx[nl.ptr[corner]:nl.ptr[corner + 1]]
    assert (x[row] > L / 2).any() and (y[row] > L / 2).any()


def test_rebuild_only_after_half_skin_displacement():
    x, y, L = jittered_lattice(16, jitter=0.1)
    nl = NeighbourList(L, L, 2.5, 0.4)
    nl.build(x, y)
    assert not nl.update(x + 0.15, y)
    assert nl.builds == 1
    assert nl.update(x + 0.25, y)
    assert nl.builds == 2


def test_sorting_by_position_restores_the_lattice_order():
    """The periodic re-ordering (Solver._sort_by_position) permutes every state array alike
    and puts a shuffled lattice back in the geometry's row-major order."""
    from worker.sph import SPHConfig
    from worker.sph.geometry import build_geometry
    from worker.sph.integrator import Solver, State

    cfg = SPHConfig(nx=1, ny=1, dx=2.5e-4 / 20, deposition=False, inject=False)
    g = build_geometry(cfg)
    ref = State.initial(cfg, g)
    ref.C[:] = np.arange(g.n_total)              # a label to follow the particles
    st = State.initial(cfg, g)
    p = np.random.default_rng(5).permutation(g.n_total)
    for name, arr in ref.arrays().items():
        setattr(st, name, arr[p].copy())
    s = Solver(cfg, g, st)
    s._sort_by_position()
    assert np.array_equal(st.C, np.arange(g.n_total))
    for name in ("x", "y", "kind", "nsx", "nsy"):
        assert np.array_equal(getattr(st, name), getattr(ref, name)), name
