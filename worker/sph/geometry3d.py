"""Particle geometry of 3-D pore-scale runs (issue 17): sphere packs and a plane channel.

Both put particles on the cubic lattice ``((i + 1/2) dx, (j + 1/2) dx, (k + 1/2) dx)`` of a
box periodic in x, y and z (:class:`~worker.sph.neighbours.NeighbourList3D`):

* :func:`pack_geometry`: the periodic cube of a :class:`~worker.sph.sphere_packs.SpherePack`
  (the simple-cubic, BCC and FCC arrays of Zick and Homsy 1982, or a random pack). A site in
  the pore (signed distance to the nearest sphere surface ``sd > 0``) is fluid, one within
  ``wall_depth`` below a surface (``-wall_depth < sd <= 0``) is a wall particle, deeper ones
  are dropped: walls fill the kernel support of every fluid particle, as in 2-D.
* :func:`channel_geometry`: fluid between two plates normal to y (the gap an integer number
  of spacings), each plate ``wall_depth`` thick and the two plates' walls adjacent across
  the periodic y boundary; periodic in x (the flow) and z. For plane Poiseuille flow.

Every particle carries its signed distance ``sd`` to the nearest solid surface (> 0 in the
pore) and the surface's normal at the nearest point, pointing out of the solid into the pore:
the wall conditions of :mod:`worker.sph.fluid3d` use the exact geometric normal (grains have
an analytic surface; the (10) normal from the particles is for deposits,
:func:`worker.sph.fluid3d.deposit_prepare_3d`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from scipy import ndimage

from worker.sph.kernel import KIND_FLUID, KIND_WALL
from worker.sph.neighbours import min_image
from worker.sph.sphere_packs import SpherePack


@dataclass(frozen=True)
class Geometry3D:
    """Particles of a 3-D run: positions, kinds, signed distances and surface normals.

    ``sd`` (> 0 in the pore) and ``(nx, ny, nz)`` (out of the solid) are per particle, fixed
    for walls (they do not move) and the initial values for fluid. ``kind_name`` is
    ``"pack"`` or ``"channel"``; ``pack`` holds the spheres of a pack geometry, ``gap`` the
    plate spacing of a channel.
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    kind: np.ndarray
    sd: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    nz: np.ndarray
    dx: float
    h: float
    Lx: float
    Ly: float
    Lz: float
    kind_name: str
    pack: SpherePack | None = None
    gap: float = 0.0
    y_bottom: float = 0.0

    @property
    def n_total(self) -> int:
        return int(self.x.size)

    @property
    def n_fluid(self) -> int:
        return int(np.count_nonzero(self.kind == KIND_FLUID))

    @property
    def n_wall(self) -> int:
        return int(np.count_nonzero(self.kind == KIND_WALL))

    @property
    def volume(self) -> float:
        return self.Lx * self.Ly * self.Lz

    @property
    def porosity_discrete(self) -> float:
        """Fluid particles' lattice volume over the box (the discrete pore fraction)."""
        return self.n_fluid * self.dx ** 3 / self.volume


@njit(cache=True, parallel=True)
def sphere_distance(x: np.ndarray, y: np.ndarray, z: np.ndarray, centres: np.ndarray,
                    radii: np.ndarray, L: float, sd: np.ndarray, nx: np.ndarray, ny: np.ndarray,
                    nz: np.ndarray) -> None:
    """Signed distance to the nearest sphere surface (``|p - c| - a``, minimum image, > 0 in
    the pore) and that sphere's outward normal, by brute force over the spheres (fine for
    ~100 spheres). Exact outside the union of spheres. Inside an overlap (consolidated
    packs) it is minus the depth in the sphere the point is deepest in, which is no deeper
    than the depth below the union's surface: every site less than ``h`` below the union's
    surface is kept as a wall, with a few deeper ones besides."""
    n = x.size
    m = radii.size
    for i in prange(n):
        best = np.inf
        bx = 0.0
        by = 0.0
        bz = 1.0
        for s in range(m):
            rx = min_image(x[i] - centres[s, 0], L)
            ry = min_image(y[i] - centres[s, 1], L)
            rz = min_image(z[i] - centres[s, 2], L)
            r = math.sqrt(rx * rx + ry * ry + rz * rz)
            d = r - radii[s]
            if d < best:
                best = d
                if r > 0.0:
                    bx = rx / r
                    by = ry / r
                    bz = rz / r
                else:
                    bx = 0.0
                    by = 0.0
                    bz = 1.0
        sd[i] = best
        nx[i] = bx
        ny[i] = by
        nz[i] = bz


def _lattice(nx: int, ny: int, nz: int, dx: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic lattice sites, x fastest (the order :meth:`NeighbourList3D.sort_order` gives)."""
    k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    return ((i.ravel() + 0.5) * dx, (j.ravel() + 0.5) * dx, (k.ravel() + 0.5) * dx)


def _check(dx: float, h_factor: float, wall_depth_factor: float) -> None:
    if not dx > 0:
        raise ValueError(f"dx must be > 0, got {dx}")
    if not h_factor >= 1.5:
        raise ValueError(f"h_factor must be >= 1.5, got {h_factor}")
    if not wall_depth_factor >= 1.0:
        raise ValueError(f"wall_depth_factor must be >= 1 (walls fill the kernel support), "
                         f"got {wall_depth_factor}")


#: Default share of fluid in a site's kernel sum below which the site is a crevice (below).
CREVICE_SHARE = 0.45


def crevice_sites(fluid: np.ndarray, h_factor: float, share_min: float) -> np.ndarray:
    """The fluid sites of a periodic lattice (``fluid``: a boolean grid) whose kernel sum is
    less than ``share_min`` fluid, found again after each fill until none is left.

    Where beads touch or overlap, the pore closes to a crease thinner than a spacing: a fluid
    particle there sees a kernel sum mostly of wall (the lattice's share there is 0.27-0.45
    at a 0.27-porosity pack, where a plane wall leaves 0.5 or more), its pressure and viscous
    terms are dominated by the wall extrapolation, and its density runs away (to 18 % in 100
    steps at a share of 0.3 filled, then the run diverges; 0.1 % at 0.45). Such creases carry
    no flow worth resolving at this spacing: their sites are filled (made wall, at rest on
    the surface). Sites near a lone convex surface or a plane wall are never filled (share
    >= 0.5).
    """
    r = int(math.floor(h_factor))
    offs = np.arange(-r, r + 1, dtype=float)
    dz, dy, dx = np.meshgrid(offs, offs, offs, indexing="ij")
    q = np.sqrt(dx * dx + dy * dy + dz * dz) / h_factor
    stencil = np.where(q < 1.0, (1.0 - q) ** 4 * (1.0 + 4.0 * q), 0.0)   # Wendland C2 shape
    total = stencil.sum()
    filled = np.zeros_like(fluid)
    current = fluid.copy()
    for _ in range(20):
        share = ndimage.convolve(current.astype(float), stencil, mode="wrap") / total
        new = current & (share < share_min)
        if not new.any():
            break
        current &= ~new
        filled |= new
    return filled


def cube_spacing(L: float, dx: float) -> float:
    """The spacing a cube of side ``L`` is laid with for a requested ``dx``: ``L / round(L /
    dx)`` (at least one spacing), so that the periodic cube holds whole spacings."""
    return L / max(1, round(L / dx))


def pack_geometry(pack: SpherePack, dx: float, h_factor: float = 2.5,
                  wall_depth_factor: float = 1.0,
                  crevice_share: float = CREVICE_SHARE) -> Geometry3D:
    """Fluid and wall particles of a sphere pack's periodic cube (see the module docstring).

    The spacing is adjusted to ``L / round(L / dx)`` so that the cube holds whole spacings;
    ``h = h_factor dx``, walls reach ``wall_depth_factor h`` below the surfaces. Fluid sites
    in crevices (:func:`crevice_sites`, ``crevice_share``; 0: none) are walls on the surface
    (``sd = 0``).
    """
    _check(dx, h_factor, wall_depth_factor)
    dx = cube_spacing(pack.L, dx)
    n = round(pack.L / dx)
    h = h_factor * dx
    x, y, z = _lattice(n, n, n, dx)
    sd, nxs, nys, nzs = (np.empty(x.size) for _ in range(4))
    sphere_distance(x, y, z, np.ascontiguousarray(pack.centres, dtype=float),
                    np.ascontiguousarray(pack.radii, dtype=float), pack.L, sd, nxs, nys, nzs)
    if crevice_share > 0.0:
        filled = crevice_sites((sd > 0.0).reshape(n, n, n), h_factor, crevice_share).ravel()
        sd[filled] = 0.0
    keep = sd > -wall_depth_factor * h
    kind = np.where(sd[keep] > 0.0, KIND_FLUID, KIND_WALL).astype(np.int8)
    return Geometry3D(x=x[keep], y=y[keep], z=z[keep], kind=kind, sd=sd[keep], nx=nxs[keep],
                      ny=nys[keep], nz=nzs[keep], dx=dx, h=h, Lx=pack.L, Ly=pack.L, Lz=pack.L,
                      kind_name="pack", pack=pack)


def channel_geometry(gap: float, dx: float, length: float | None = None,
                     depth: float | None = None, h_factor: float = 2.5,
                     wall_depth_factor: float = 1.0) -> Geometry3D:
    """Plane channel: fluid for ``y_bottom < y < y_bottom + gap`` between two plates.

    ``gap`` holds ``round(gap / dx)`` spacings (``dx`` adjusted); each plate holds the
    layers less than ``wall_depth_factor h`` deep (as a pack's walls: a layer exactly ``h``
    deep has zero kernel weight). ``length`` (x, the flow) and ``depth``
    (z) are rounded to whole spacings and default to the smallest the neighbour list takes
    (3 cells of ``1.1 h``).
    """
    _check(dx, h_factor, wall_depth_factor)
    if not gap > 0:
        raise ValueError(f"gap must be > 0, got {gap}")
    ng = max(1, round(gap / dx))
    dx = gap / ng
    h = h_factor * dx
    nw = math.ceil(wall_depth_factor * h / dx - 0.5 - 1e-9)
    n_min = math.ceil(3 * 1.1 * h / dx + 1e-9)
    nxl = n_min if length is None else max(n_min, round(length / dx))
    nzl = n_min if depth is None else max(n_min, round(depth / dx))
    ny = ng + 2 * nw
    x, y, z = _lattice(nxl, ny, nzl, dx)
    y0 = nw * dx
    y1 = y0 + gap
    d_lo = y - y0
    d_hi = y1 - y
    sd = np.minimum(d_lo, d_hi)
    # a wall layer of one plate is nearer the other plate across the periodic boundary only
    # if the walls were thicker than the gap; the plate is the one the site belongs to
    bottom = y < 0.5 * (y0 + y1)
    sd = np.where(y < y0, d_lo, np.where(y > y1, d_hi, sd))
    nys = np.where(bottom, 1.0, -1.0)
    kind = np.where(sd > 0.0, KIND_FLUID, KIND_WALL).astype(np.int8)
    zero = np.zeros(x.size)
    return Geometry3D(x=x, y=y, z=z, kind=kind, sd=sd, nx=zero.copy(), ny=nys, nz=zero.copy(),
                      dx=dx, h=h, Lx=nxl * dx, Ly=ny * dx, Lz=nzl * dx, kind_name="channel",
                      gap=gap, y_bottom=y0)


def signed_distance_of(geom: Geometry3D, x: np.ndarray, y: np.ndarray, z: np.ndarray,
                       sd: np.ndarray, nx: np.ndarray, ny: np.ndarray, nz: np.ndarray) -> None:
    """Recompute ``sd`` and the normals at the positions ``(x, y, z)`` (fluid particles move:
    the wall extrapolation needs their current distance to the surface)."""
    if geom.kind_name == "pack":
        assert geom.pack is not None
        sphere_distance(x, y, z, np.ascontiguousarray(geom.pack.centres, dtype=float),
                        np.ascontiguousarray(geom.pack.radii, dtype=float), geom.pack.L,
                        sd, nx, ny, nz)
    else:
        _channel_distance(y, geom.y_bottom, geom.gap, sd, ny)
        nx[:] = 0.0
        nz[:] = 0.0


@njit(cache=True, parallel=True)
def _channel_distance(y, y0, gap, sd, ny):
    y1 = y0 + gap
    for i in prange(y.size):
        if y[i] < 0.5 * (y0 + y1):
            sd[i] = y[i] - y0
            ny[i] = 1.0
        else:
            sd[i] = y1 - y[i]
            ny[i] = -1.0
