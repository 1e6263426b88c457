"""The Stokes reference for cubic sphere arrays (validation/stokes_sphere_arrays.py).

It is what BCC and FCC SPH runs are checked against, so it is checked itself: the periodic
Green's function against its own splitting and Hasimoto's constant, the drag against Zick
and Homsy's simple-cubic values, and the stored table against a fresh solve."""

from __future__ import annotations

import math

import numpy as np
import pytest

from validation.stokes_sphere_arrays import (
    HASIMOTO_SC,
    REFERENCE,
    ZICK_HOMSY_SC,
    PeriodicStokeslet,
    dilute_constant,
    drag,
    reference_drag,
)
from worker.sph.sphere_array_drag import COMPUTED_BCC_FCC, DILUTE_ALPHA, drag_coefficient


@pytest.mark.parametrize("lattice", ["sc", "bcc", "fcc"])
def test_ewald_sum_does_not_depend_on_the_splitting(lattice):
    """The real- and reciprocal-space shares move by orders of magnitude between xi = 3 and
    xi = 6; their sum is the one periodic Stokeslet. Bound 1e-12 relative (both sums are cut
    at 1e-14 of their leading term; measured 3e-15 to 8e-15)."""
    rng = np.random.default_rng(7)
    X, Y = rng.uniform(-0.3, 0.3, (15, 3)), rng.uniform(-0.3, 0.3, (12, 3))
    g3 = PeriodicStokeslet(lattice, reach=1.1, xi=3.0).matrix(X, Y)
    g6 = PeriodicStokeslet(lattice, reach=1.1, xi=6.0).matrix(X, Y)
    assert np.abs(g3 - g6).max() < 1e-12 * np.abs(g3).max()
    # symmetric tensor, and G(-d) = G(d)
    blocks = g3.reshape(15, 3, 12, 3)
    assert np.allclose(blocks, blocks.transpose(0, 3, 2, 1), rtol=0, atol=1e-13)
    assert np.allclose(PeriodicStokeslet(lattice, reach=1.1).matrix(Y, X),
                       g3.reshape(15, 3, 12, 3).transpose(2, 1, 0, 3).reshape(36, 45),
                       rtol=0, atol=1e-12)


def test_stokeslet_is_periodic_on_the_lattice():
    """Shifting the target by a lattice vector leaves G unchanged (to 1e-12 of its size)."""
    from validation.stokes_sphere_arrays import PRIMITIVE

    rng = np.random.default_rng(3)
    X, Y = rng.uniform(-0.2, 0.2, (6, 3)), rng.uniform(-0.2, 0.2, (5, 3))
    for lattice in ("bcc", "fcc"):
        g = PeriodicStokeslet(lattice, reach=2.0)
        a = g.matrix(X, Y)
        b = g.matrix(X + PRIMITIVE[lattice][0], Y)
        assert np.abs(a - b).max() < 1e-12 * np.abs(a).max()


@pytest.mark.parametrize("lattice", ["bcc", "fcc"])
def test_stokeslet_is_the_sum_over_simple_cubic_sublattices(lattice):
    """A BCC (FCC) lattice of cube side 1 is 2 (4) simple-cubic lattices of side 1, shifted
    by the conventional cell's sites, so its Stokeslet is the sum of theirs (the back forces
    add to ``-F / V`` of the primitive cell). An independent check of the skewed lattices'
    image and reciprocal sums; bound 1e-12 of the entries (measured 1e-14)."""
    from validation.stokes_sphere_arrays import LATTICES

    rng = np.random.default_rng(5)
    X, Y = rng.uniform(-0.25, 0.25, (8, 3)), rng.uniform(-0.25, 0.25, (6, 3))
    sites = LATTICES[lattice] - LATTICES[lattice][0]
    sc = PeriodicStokeslet("sc", reach=2.0)
    summed = sum(sc.matrix(X, Y + b) for b in sites)
    direct = PeriodicStokeslet(lattice, reach=2.0).matrix(X, Y)
    assert np.abs(summed - direct).max() < 1e-12 * np.abs(direct).max()


def test_primitive_cell_solve_is_the_conventional_cube_solve():
    """The drag solved with one sphere in the primitive cell equals that of every sphere of
    the conventional cube solved together with the simple-cubic Stokeslet (BCC, c = 0.4,
    100 sources a sphere; measured 1e-13 apart at 200 and 400)."""
    d1 = drag("bcc", 0.4, 100)
    d2 = drag("bcc", 0.4, 100, conventional=True)
    assert d1.K_ZH == pytest.approx(d2.K_ZH, rel=1e-10)


def test_simple_cubic_constant_is_hasimotos():
    """The images slow a point force's own position by ``2.837297 F / (6 pi mu L)``
    (Hasimoto 1959), i.e. the regular part ``-8/6 * 2.837297``; his constant is given to 7
    digits, so the bound is 2e-7 relative. Its dilute drag, 1.7601 c^(1/3), follows."""
    C = PeriodicStokeslet("sc", reach=0.0).regular_part_at_origin()
    assert C == pytest.approx(-8.0 * HASIMOTO_SC / 6.0, rel=2e-7)
    assert dilute_constant("sc") == pytest.approx(1.7601, abs=5e-5)


def test_drag_matches_zick_and_homsy_simple_cubic():
    """Zick and Homsy's 4.292 (c = 0.125) and 15.4 (c = 0.343), to the digits they give
    (half a unit of their last digit: 1.2e-4 and 3.2e-3 relative); 400 sources, 2 s each."""
    for c, zh in ZICK_HOMSY_SC.items():
        d = drag("sc", c, 400)
        digits = 1e-3 if c == 0.125 else 0.1
        assert abs(d.K_ZH - zh) <= 0.5 * digits, d
        assert d.residual < 1e-3


def test_drag_tends_to_the_dilute_limit():
    """At c = 0.001 the first correction ``1 / (1 - alpha c^(1/3))`` is the whole answer to
    O(c) = 1e-3 (the next term is ``+c`` in the denominator). Checked for BCC and FCC, whose
    alpha comes from the same Green's function, to 2e-3 relative."""
    for lattice in ("bcc", "fcc"):
        d = drag(lattice, 0.001, 100)
        assert d.K_ZH == pytest.approx(1.0 / (1.0 - dilute_constant(lattice) * 0.1), rel=2e-3)


def test_drag_converges_geometrically_with_the_sources():
    """BCC at c = 0.4: going from 200 to 400 sources must change K_ZH by at most a tenth of
    what going from 100 to 200 did (measured at 200 -> 400 -> 800: changes of 1.4e-4, then
    5.1e-7 relative)."""
    k = [drag("bcc", 0.4, n).K_ZH for n in (100, 200, 400)]
    assert abs(k[2] - k[1]) < 0.1 * abs(k[1] - k[0])


def test_stored_table_is_what_the_solver_gives():
    """Every stored value short of touching (a / half-gap <= 0.85) is re-solved at 400
    sources and must agree to 2e-4 relative (the 400 -> 800 change there is at most 1.4e-4);
    :func:`reference_drag` returns the table's value where there is one."""
    from validation.stokes_sphere_arrays import TOUCHING

    for (lattice, c), value in REFERENCE.items():
        assert reference_drag(lattice, c) == value
        if (c / TOUCHING[lattice]) ** (1 / 3) <= 0.85:
            assert drag(lattice, c, 400).K_ZH == pytest.approx(value, rel=2e-4), (lattice, c)
    assert math.isfinite(reference_drag("bcc", 0.3, sources=200))


def test_worker_table_is_the_reference_and_its_dilute_constants():
    """The worker's drag table (what sizes 3-D runs and is reported beside their drag) holds
    this module's BCC and FCC values, and its dilute constants are this Green's function's
    (to the 6 digits stored)."""
    for lattice, table in COMPUTED_BCC_FCC.items():
        for c, value in table.items():
            assert REFERENCE[(lattice, c)] == value
    for lattice, alpha in DILUTE_ALPHA.items():
        assert alpha == pytest.approx(dilute_constant(lattice), abs=5e-6)


@pytest.mark.parametrize(("lattice", "c", "bound"), [
    ("sc", 0.05, 0.025), ("sc", 0.25, 0.025),
    ("bcc", 0.15, 0.005), ("bcc", 0.45, 0.005), ("fcc", 0.25, 0.005), ("fcc", 0.45, 0.005)])
def test_interpolated_drag_between_the_table_points(lattice, c, bound):
    """``drag_coefficient`` between the tables' points against a fresh solve (200 sources:
    within 1e-3 of the converged value at these fractions). Simple cubic has three published
    points, so 2.5 %; BCC and FCC seven points from 0.05 to 0.6, so 0.5 %. Measured: SC
    -1.7 % and +0.5 %, BCC and FCC within 0.06 % (docs/sph3d.md)."""
    fresh = drag(lattice, c, 200).K_ZH
    assert drag_coefficient(lattice, c) == pytest.approx(fresh, rel=bound)
