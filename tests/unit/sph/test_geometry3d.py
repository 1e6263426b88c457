"""3-D particle geometry (issue 17): sphere packs and the plane channel on the cubic lattice.

Distances are compared with :meth:`SpherePack.signed_distance` to 1e-12 (the same formula
in another order: round-off ~1e-16 of L). Discrete porosities are compared with the exact
ones within the lattice's sampling error: a sphere of radius a/dx ~ 6 sampled at the
lattice sites has a volume error of a few 0.1 % of the cell (tolerance 2 % of the pore).
"""

import math

import numpy as np
import pytest

from worker.sph.geometry3d import channel_geometry, pack_geometry, signed_distance_of
from worker.sph.kernel import KIND_FLUID, KIND_WALL
from worker.sph.sphere_packs import cubic_array, random_pack


@pytest.mark.parametrize("lattice", ["sc", "bcc", "fcc"])
def test_pack_geometry_kinds_distances_normals(lattice):
    pack = cubic_array(lattice, 0.3, L=1.0)
    geom = pack_geometry(pack, dx=1.0 / 20)
    assert geom.dx == pytest.approx(0.05)
    assert geom.h == pytest.approx(2.5 * 0.05)
    fluid = geom.kind == KIND_FLUID
    wall = geom.kind == KIND_WALL
    assert fluid.sum() + wall.sum() == geom.n_total
    assert np.all(geom.sd[fluid] > 0.0)
    assert np.all((geom.sd[wall] <= 0.0) & (geom.sd[wall] > -geom.h))
    pts = np.column_stack([geom.x, geom.y, geom.z])
    np.testing.assert_allclose(geom.sd, pack.signed_distance(pts), atol=1e-12)
    norm = np.sqrt(geom.nx ** 2 + geom.ny ** 2 + geom.nz ** 2)
    np.testing.assert_allclose(norm, 1.0, atol=1e-12)
    # the normal points from the nearest centre to the particle (out of the solid)
    assert geom.porosity_discrete == pytest.approx(0.7, rel=0.02)


def test_pack_geometry_walls_fill_the_support():
    """Every lattice site within h of a fluid particle is a particle (dropped sites lie
    deeper than h below a surface, fluid particles above it)."""
    pack = cubic_array("sc", 0.2, L=1.0)
    geom = pack_geometry(pack, dx=1.0 / 16)
    n = 16
    g = (np.arange(n) + 0.5) / n
    Z, Y, X = np.meshgrid(g, g, g, indexing="ij")
    sites = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    sd = pack.signed_distance(sites)
    dropped = sites[sd <= -geom.h]
    assert geom.n_total + len(dropped) == n ** 3
    fluid = np.column_stack([geom.x, geom.y, geom.z])[geom.kind == KIND_FLUID]
    d = dropped[:, None, :] - fluid[None, :, :]
    d -= np.round(d)
    assert np.sqrt((d * d).sum(axis=2)).min() >= geom.h - 1e-12


def test_random_pack_geometry():
    pack = random_pack(4, 0.2, 0.25, porosity=0.6, seed=3)
    geom = pack_geometry(pack, dx=pack.L / 16, crevice_share=0.0)   # exact distances
    pts = np.column_stack([geom.x, geom.y, geom.z])
    np.testing.assert_allclose(geom.sd, pack.signed_distance(pts), atol=1e-12)
    assert geom.porosity_discrete == pytest.approx(pack.porosity(64), abs=0.03)


def test_channel_geometry():
    geom = channel_geometry(gap=1.2e-4, dx=1e-5)
    fluid = geom.kind == KIND_FLUID
    layers = np.unique(np.round(geom.y[fluid] / geom.dx, 6))
    assert layers.size == 12
    assert geom.y[fluid].min() == pytest.approx(geom.y_bottom + 0.5 * geom.dx)
    nw = math.ceil(geom.h / geom.dx - 0.5 - 1e-9)     # layers less than h deep
    assert geom.Ly == pytest.approx((12 + 2 * nw) * geom.dx)
    # the neighbour list needs three cells of h + skin each way
    assert geom.Lx >= 3 * 1.1 * geom.h and geom.Lz >= 3 * 1.1 * geom.h
    np.testing.assert_allclose(geom.sd, np.where(geom.ny > 0, geom.y - geom.y_bottom,
                                                 geom.y_bottom + geom.gap - geom.y))
    assert np.all(geom.sd[~fluid] > -geom.h)
    # recomputing at the stored positions gives the stored values
    sd, nx, ny, nz = (np.empty(geom.n_total) for _ in range(4))
    signed_distance_of(geom, geom.x, geom.y, geom.z, sd, nx, ny, nz)
    np.testing.assert_allclose(sd, geom.sd, atol=1e-15)
    np.testing.assert_array_equal(ny, geom.ny)


@pytest.mark.parametrize("kwargs, field", [({"dx": 0.0}, "dx"), ({"h_factor": 1.0}, "h_factor"),
                                           ({"wall_depth_factor": 0.5}, "wall_depth_factor")])
def test_geometry_rejects_bad_parameters(kwargs, field):
    args = {"dx": 0.05, "h_factor": 2.5, "wall_depth_factor": 1.0} | kwargs
    with pytest.raises(ValueError, match=field):
        pack_geometry(cubic_array("sc", 0.1), **args)


def test_crevices_where_beads_touch_are_filled_and_nothing_else():
    """A consolidated pack (8 beads, porosity 0.27, 24 spacings): the fluid sites whose kernel
    sum is under 0.45 fluid are filled (made walls at rest on the surface, sd = 0), and every
    one of them lies in a crease, within 2 dx of two or more beads (200 of 3,722 here); a lone
    convex sphere has none at any share up to a plane wall's (0.5), nor has the open pore."""
    from worker.sph.sphere_packs import SpherePack

    pack = random_pack(8, 7.5e-5, 8.5e-5, 0.27, 1)
    dx = pack.L / 24
    open_geom = pack_geometry(pack, dx, crevice_share=0.0)
    filled_geom = pack_geometry(pack, dx, crevice_share=0.45)
    newly = (open_geom.kind == KIND_FLUID) & (filled_geom.kind != KIND_FLUID)
    assert newly.sum() == open_geom.n_fluid - filled_geom.n_fluid > 0
    assert np.all(filled_geom.sd[newly] == 0.0)
    pts = np.column_stack([open_geom.x[newly], open_geom.y[newly], open_geom.z[newly]])
    d = pts[:, None, :] - pack.centres[None]
    d -= pack.L * np.round(d / pack.L)
    gap = np.sqrt((d ** 2).sum(-1)) - pack.radii[None]
    assert (gap < 2 * dx).sum(axis=1).min() >= 2
    lone = SpherePack(L=1.0, centres=np.array([[0.5, 0.5, 0.5]]), radii=np.array([0.3]),
                      kind="test")
    assert pack_geometry(lone, 1 / 24, crevice_share=0.49).n_fluid == \
        pack_geometry(lone, 1 / 24, crevice_share=0.0).n_fluid
