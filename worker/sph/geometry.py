"""Particle geometry: the periodic square array of grains, or a plane channel (for Poiseuille).

Fluid particles sit on a square lattice ``((i + o) dx, (j + o) dx)`` in the pore space;
wall particles on the same lattice fill the solid to ``wall_depth_factor * h`` below its
surface (deeper solid is left empty: no fluid particle can see it). ``dx`` is adjusted so
that a cell (``S``, or the channel gap) holds a whole number of spacings. The offset ``o`` is
1/2 (sites at the lattice cells' centres) except in an array with the fitted walls whose
throats are narrower than :data:`REGISTER_THROATS_BELOW` spacings, where :func:`lattice_offset`
chooses it so that the throat's outermost fluid layer keeps out of the band of distances
from the grain where a throat a few spacings wide loses accuracy (docs/sph-validation.md,
"Lattice registration").

Signed distance ``sd`` to the solid surface (> 0 in the pore) is analytic for both
geometries; the solver uses it for the no-slip extrapolation into the walls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from worker.sph.config import SPHConfig
from worker.sph.kernel import KIND_FLUID, KIND_WALL

GEOM_ARRAY = 0
GEOM_CHANNEL = 1


@njit(cache=True, inline="always")
def signed_distance(x: float, y: float, gtype: int, gp: np.ndarray) -> float:
    """Distance to the nearest solid surface, > 0 in the pore space, < 0 inside the solid."""
    if gtype == GEOM_ARRAY:
        S = gp[0]
        R = gp[1]
        cx = (math.floor(x / S) + 0.5) * S
        cy = (math.floor(y / S) + 0.5) * S
        return math.sqrt((x - cx) ** 2 + (y - cy) ** 2) - R
    H = gp[0]
    Ly = gp[1]
    yy = y - math.floor(y / Ly) * Ly
    if yy < H:
        return min(yy, H - yy)
    return -min(yy - H, Ly - yy)


@njit(cache=True, inline="always")
def surface_normal(x: float, y: float, gtype: int, gp: np.ndarray) -> tuple[float, float]:
    """Unit gradient of the signed distance: the outward normal of the solid (into the pore)."""
    if gtype == GEOM_ARRAY:
        S = gp[0]
        cx = (math.floor(x / S) + 0.5) * S
        cy = (math.floor(y / S) + 0.5) * S
        dx = x - cx
        dy = y - cy
        r = math.sqrt(dx * dx + dy * dy)
        if r == 0.0:
            return 1.0, 0.0
        return dx / r, dy / r
    H = gp[0]
    Ly = gp[1]
    yy = y - math.floor(y / Ly) * Ly
    if yy < H:
        return (0.0, 1.0) if yy < H - yy else (0.0, -1.0)
    return (0.0, -1.0) if yy - H < Ly - yy else (0.0, 1.0)


#: Throats (``S - D``) narrower than this many spacings get the lattice registered to them;
#: at 10 spacings and wider the two registrations' K differ by under 0.5 % (measured at
#: S/dx = 30-80), so the cell-centred lattice is kept there.
REGISTER_THROATS_BELOW = 10.0
#: Distances from the grain's surface, in spacings, where the throat's outermost fluid layer
#: costs accuracy in a narrow throat: K of the square array is up to 3 % (S/dx = 60) or 7 %
#: (S/dx = 40) high with the layer there, and within 1.4 % and 2.0 % with it outside
#: (docs/sph-validation.md; measured with the second-order wall fit; with the third-order
#: one the band still costs 0.1-0.5 % at S/dx = 60). The band is half a spacing wide, so
#: exactly one of the two symmetric registrations keeps the layer out of it.
NEAR_WALL_BAND = (0.15, 0.65)


def outer_layer_gap(n_cell: int, radius_spacings: float, offset: float) -> float:
    """Distance, in spacings, from a grain's surface to the nearest fluid site on the line
    through the grain centres, for a cell of ``n_cell`` spacings, a grain of radius
    ``radius_spacings`` and lattice sites at ``(i + offset) dx``; in ``(0, 1]``."""
    first = (offset - 0.5 * n_cell - radius_spacings) % 1.0  # site offsets from the centre: k + a
    return 1.0 if first == 0.0 else first


def lattice_offset(cfg: SPHConfig) -> float:
    """The lattice's site offset ``o`` (sites at ``(i + o) dx``): 1/2 unless the array's throats
    are narrower than :data:`REGISTER_THROATS_BELOW` spacings and the cell-centred lattice puts
    their outermost fluid layer inside :data:`NEAR_WALL_BAND`; then 0 (sites at the lattice
    nodes, half a spacing over, which moves that layer by half a spacing, out of the band).
    Only with ``wall_condition = "surface"``, the treatment the band was measured with: the
    paper's condition puts its no-slip at the wall particles, so it gains nothing from it
    (at S/dx = 40 the paper's geometry is 5.0 % off cell-centred and 7.6 % registered)."""
    if cfg.geometry != "array" or cfg.wall_condition != "surface":
        return 0.5
    dx = cfg.dx_effective
    n_cell = round(cfg.S / dx)
    r = 0.5 * cfg.D / dx
    if n_cell - 2.0 * r >= REGISTER_THROATS_BELOW:
        return 0.5
    low, high = NEAR_WALL_BAND
    return 0.0 if low < outer_layer_gap(n_cell, r, 0.5) < high else 0.5


@dataclass
class Geometry:
    """Initial particles and the numbers that describe them."""

    x: np.ndarray
    y: np.ndarray
    kind: np.ndarray
    Lx: float
    Ly: float
    dx: float
    h: float
    gtype: int
    gparams: np.ndarray
    porosity_geometric: float
    n_fluid: int
    n_wall: int
    lattice_offset: float

    @property
    def n_total(self) -> int:
        return int(self.x.size)

    @property
    def porosity_discrete(self) -> float:
        return self.n_fluid * self.dx * self.dx / (self.Lx * self.Ly)

    def summary(self) -> dict[str, float | int]:
        return {
            "n_fluid": self.n_fluid, "n_wall": self.n_wall, "n_total": self.n_total,
            "Lx": self.Lx, "Ly": self.Ly, "dx": self.dx, "h": self.h,
            "porosity_geometric": self.porosity_geometric,
            "porosity_discrete": self.porosity_discrete, "lattice_offset": self.lattice_offset,
        }


@dataclass(frozen=True)
class Grain:
    """A solid disc of the array: centre (m) and radius (m)."""

    x: float
    y: float
    radius: float


@dataclass(frozen=True)
class Plate:
    """A solid band across the whole domain (the channel's wall), ``y_low <= y < y_high`` (m)."""

    y_low: float
    y_high: float


@dataclass(frozen=True)
class SolidLayout:
    """Where the solid is, as the signed distance sees it: the grains of an array, or the plate of
    a channel (one of the two lists is empty), in a domain ``[0, Lx) x [0, Ly)``."""

    geometry: str
    Lx: float
    Ly: float
    grains: list[Grain]
    plates: list[Plate]


@dataclass(frozen=True)
class _Domain:
    Nx: int
    Ny: int
    Lx: float
    Ly: float
    gtype: int
    gparams: np.ndarray
    porosity: float


def _domain(cfg: SPHConfig) -> _Domain:
    """The lattice size, domain and analytic solid of a configuration."""
    dx = cfg.dx_effective
    if cfg.geometry == "array":
        n_cell = round(cfg.S / dx)
        return _Domain(Nx=cfg.nx * n_cell, Ny=cfg.ny * n_cell, Lx=cfg.nx * cfg.S, Ly=cfg.ny * cfg.S,
                       gtype=GEOM_ARRAY, gparams=np.array([cfg.S, cfg.D / 2.0]),
                       porosity=1.0 - math.pi * cfg.D ** 2 / (4.0 * cfg.S ** 2))
    H = cfg.channel_width
    depth = cfg.wall_depth_factor * cfg.h
    n_solid = math.ceil((2.0 * depth + cfg.h) / dx - 1e-9)
    Ny = round(H / dx) + n_solid
    Nx = max(1, round(cfg.channel_length / dx))
    Lx, Ly = Nx * dx, Ny * dx
    return _Domain(Nx=Nx, Ny=Ny, Lx=Lx, Ly=Ly, gtype=GEOM_CHANNEL, gparams=np.array([H, Ly]),
                   porosity=H / Ly)


def solid_layout(cfg: SPHConfig) -> SolidLayout:
    """The solid of a configuration without laying out its particles: grain ``(i, j)`` of the
    array is centred at ``((i + 1/2) S, (j + 1/2) S)`` with radius ``D / 2``; the channel's
    plate fills ``channel_width <= y < Ly``."""
    cfg.validate()
    d = _domain(cfg)
    if d.gtype == GEOM_ARRAY:
        S, R = float(d.gparams[0]), float(d.gparams[1])
        grains = [Grain((i + 0.5) * S, (j + 0.5) * S, R) for i in range(cfg.nx) for j in range(cfg.ny)]
        return SolidLayout(cfg.geometry, d.Lx, d.Ly, grains, [])
    return SolidLayout(cfg.geometry, d.Lx, d.Ly, [], [Plate(float(d.gparams[0]), d.Ly)])


def build_geometry(cfg: SPHConfig) -> Geometry:
    """Lay the lattice, classify sites as fluid / wall / empty and return the particles."""
    cfg.validate()
    dx = cfg.dx_effective
    h = cfg.h
    depth = cfg.wall_depth_factor * h
    d = _domain(cfg)
    Nx, Ny, Lx, Ly, gtype, gp = d.Nx, d.Ny, d.Lx, d.Ly, d.gtype, d.gparams
    if min(Lx, Ly) < 3.0 * h * (1.0 + cfg.skin_factor):
        raise ValueError(f"domain {Lx:.3g} x {Ly:.3g} m is smaller than 3 kernel supports "
                         f"({3 * h:.3g} m): refine dx or enlarge the domain")
    offset = lattice_offset(cfg)
    ii, jj = np.meshgrid(np.arange(Nx), np.arange(Ny), indexing="xy")
    xs = ((ii + offset) * dx).ravel()
    ys = ((jj + offset) * dx).ravel()
    sd = np.array([signed_distance(float(a), float(b), gtype, gp) for a, b in zip(xs, ys)])
    fluid = sd > 1e-9 * dx  # a site on the surface (the registered lattice can put one there) is wall
    wall = (~fluid) & (sd > -depth)
    keep = fluid | wall
    kind = np.where(fluid, KIND_FLUID, KIND_WALL).astype(np.int8)[keep]
    return Geometry(x=xs[keep].copy(), y=ys[keep].copy(), kind=kind, Lx=Lx, Ly=Ly, dx=dx, h=h,
                    gtype=gtype, gparams=gp, porosity_geometric=d.porosity,
                    n_fluid=int(fluid.sum()), n_wall=int(wall.sum()), lattice_offset=offset)
