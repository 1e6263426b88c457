"""Periodic sphere packs (worker/sph/sphere_packs.py): cubic arrays at their solid fraction,
random bead packs at a target porosity, reproducible from the seed."""

import math

import numpy as np
import pytest

from worker.sph.sphere_packs import OVERLAP_TOL, TOUCHING, cubic_array, random_pack

#: The slim tube's beads: 150-170 um in diameter.
R_MIN, R_MAX = 75e-6, 85e-6


@pytest.mark.parametrize(("lattice", "spheres", "c"), [
    ("sc", 1, 0.125), ("sc", 1, 0.343), ("sc", 1, TOUCHING["sc"]), ("bcc", 2, 0.5),
    ("fcc", 4, 0.6)])
def test_cubic_arrays_hold_their_solid_fraction(lattice, spheres, c):
    """Zick and Homsy's simple-cubic fractions (0.5236 is the touching limit pi/6) and one BCC
    and FCC case. The voxel count of the union (128 a side) against the exact fraction: the
    voxel error is a surface effect, measured <= 3e-4 here and 2.1e-3 at touching (the
    contacts fall between voxel centres); bound 3e-3."""
    pack = cubic_array(lattice, c, L=2.5e-4)
    assert len(pack.radii) == spheres
    assert pack.solid_volume_fraction() == pytest.approx(c, rel=1e-12)
    assert abs((1.0 - pack.porosity(128)) - c) < 3e-3
    assert pack.max_overlap() <= 1e-9          # no overlap up to the touching limit


def test_cubic_arrays_refuse_fractions_past_touching():
    pack = cubic_array("sc", TOUCHING["sc"])
    # at the limit neighbours touch: the mid-point between a sphere and its image is on both
    assert pack.signed_distance(np.array([[1.0, 0.5, 0.5]]))[0] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="solid_fraction of a sc array"):
        cubic_array("sc", 0.53)
    with pytest.raises(ValueError, match="lattice"):
        cubic_array("hcp", 0.5)


def test_a_rigid_random_pack_has_the_porosity_and_no_overlap():
    """Porosity 0.45 (above what rigid beads need): the beads' own volume gives it exactly,
    and rearrangement leaves no overlap above OVERLAP_TOL of a radius."""
    pack = random_pack(60, R_MIN, R_MAX, 0.45, seed=7)
    assert len(pack.radii) == 60
    assert R_MIN <= pack.radii.min() and pack.radii.max() <= R_MAX
    assert 1.0 - pack.solid_volume_fraction() == pytest.approx(0.45, abs=1e-12)
    assert pack.max_overlap() <= OVERLAP_TOL
    assert abs(pack.porosity(128) - 0.45) < 0.005
    assert np.all((pack.centres >= 0.0) & (pack.centres < pack.L))


def test_the_tubes_porosity_is_reached_by_consolidation():
    """Porosity 0.27, below random close packing: the radii grow by one common factor until
    the union's pore fraction is the target. Checked on a finer grid than the bisection's
    (200 against 128 a side) within the issue's 0.01 (measured 0.2699)."""
    pack = random_pack(60, R_MIN, R_MAX, 0.27, seed=3)
    assert abs(pack.porosity(200) - 0.27) < 0.01
    growth = pack.radii / np.random.default_rng(3).uniform(R_MIN, R_MAX, 60)
    assert np.allclose(growth, growth[0]) and growth[0] > 1.0
    assert pack.max_overlap() > 0.0            # consolidated beads overlap


def test_packs_are_reproducible_from_their_seed():
    a = random_pack(40, R_MIN, R_MAX, 0.40, seed=11)
    b = random_pack(40, R_MIN, R_MAX, 0.40, seed=11)
    c = random_pack(40, R_MIN, R_MAX, 0.40, seed=12)
    assert np.array_equal(a.centres, b.centres) and np.array_equal(a.radii, b.radii)
    assert not np.allclose(a.centres, c.centres)


def test_the_voxel_mask_is_the_sign_of_the_distance_at_each_voxel_centre():
    """The compiled painter (each sphere's block of voxels, periodic images wrapped) against
    the exact signed distance at every voxel centre: the same set, except where a centre lies
    on a surface to round-off (none here), on a consolidated random pack whose beads overlap
    and cross the cube's faces."""
    pack = random_pack(20, R_MIN, R_MAX, 0.27, seed=4)
    n = 40
    axis = (np.arange(n) + 0.5) * (pack.L / n)
    pts = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    sd = pack.signed_distance(pts)
    assert np.abs(sd).min() > 1e-12 * pack.L
    assert np.array_equal(pack.solid_mask(n).ravel(), sd < 0.0)


def test_signed_distance_is_the_distance_to_the_nearest_surface():
    pack = cubic_array("bcc", 0.3, L=1.0)
    a = pack.radii[0]
    pts = np.array([[0.25, 0.25, 0.25],                  # a centre
                     [0.25 + a, 0.25, 0.25],             # on its surface
                     [0.25 - 0.5, 0.25, 0.25]])          # its periodic image's side
    d = pack.signed_distance(pts)
    assert d[0] == pytest.approx(-a) and d[1] == pytest.approx(0.0, abs=1e-12)
    # (-0.25, 0.25, 0.25): 0.5 from the sphere at (0.25, 0.25, 0.25) (minimum image), sqrt(0.5)
    # from the body centre's nearest image: the nearest surface is 0.5 - a away
    assert d[2] == pytest.approx(0.5 - a)


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"n_beads": 1}, "n_beads"), ({"r_min": 9e-5}, "r_min <= r_max"), ({"porosity": 0.05}, "porosity")])
def test_bad_pack_requests_name_the_argument(kwargs, fragment):
    args = {"n_beads": 20, "r_min": R_MIN, "r_max": R_MAX, "porosity": 0.4, "seed": 0, **kwargs}
    with pytest.raises(ValueError, match=fragment):
        random_pack(**args)
    assert math.isfinite(TOUCHING["fcc"])


def test_packs_that_cannot_be_made_are_value_errors_naming_the_field():
    """Radii whose cube underflows, and beads that cannot be separated, are input errors
    (the API answers them with a 422), not run-time failures."""
    with pytest.raises(ValueError, match="r_min: radii of 1e-200"):
        random_pack(4, 1e-200, 1e-200, 0.45, seed=1)
    with pytest.raises(ValueError, match="n_beads: the beads did not separate in 3 sweeps"):
        random_pack(30, 7.5e-5, 8.5e-5, 0.42, seed=1, max_sweeps=3)
