"""Particle geometry: the periodic square array of grains, or a plane channel (for Poiseuille).

Fluid particles sit on a square lattice ``((i + o) dx, (j + o) dx)`` in the pore space;
wall particles on the same lattice fill the solid to ``wall_depth_factor * h`` below its
surface (deeper solid is left empty: no fluid particle can see it). ``dx`` is adjusted so
that a cell (``S``, or the channel gap) holds a whole number of spacings. The offset ``o`` is
1/2 (sites at the lattice cells' centres) except in an array with the fitted walls, where
:func:`lattice_offset` staggers it to 1/4 so that the two walls of every throat are crossed by
the lattice half a spacing apart in phase (docs/sph-validation.md, "The staggered lattice").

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


#: The lattice offset of an array with the fitted walls: sites at ``(i + 1/4) dx``.
#: K's error from the near-wall layers (the wall fit's and the flux sum's) depends on the
#: phase at which the lattice crosses a wall, the distance from the surface to the first
#: fluid site in spacings, periodic with one spacing. The cell's mirror through a throat's
#: middle maps sites at ``(i + o) dx`` to ``(i + 1 - o) dx``, so on a symmetric lattice
#: (``o`` = 0 or 1/2) both walls of a throat sit at the same phase and their errors add,
#: with a size that depends on where that phase falls (over 20-fold at c = 0.64, S/dx = 60).
#: At ``o = 1/4`` the two walls sit half a spacing apart in phase, so the errors' first
#: harmonic in the phase cancels between them in every throat, at every resolution (for the
#: lattice sum's leading boundary term, ``B2(t) + B2(t + 1/2) = B2(2 t) / 2``). Measured:
#: docs/sph-validation.md, "The staggered lattice".
STAGGERED_OFFSET = 0.25

#: The two lattices of a paired run (``SPHConfig.lattice_pair``): sites at ``(i + 1/8) dx``
#: and ``(i + 3/8) dx``. Their throat walls sit at phases ``t +- 3/8`` and ``t +- 1/8``; the
#: phase error's harmonic ``k`` enters a run as ``cos(2 pi k d)`` for walls at ``t +- d``, and
#: ``cos(3 pi k / 4) + cos(pi k / 4) = 0`` for every ``k`` not a multiple of 4: the mean of
#: the two runs' K keeps only harmonics 4, 8, .... The single staggered lattice cancels the
#: odd harmonics but not the second, which is what holds its order at c = 0.645 to 1.48 and
#: at 0.648 to 1.01 (docs/sph-validation.md, "The lattice pair").
PAIR_OFFSETS = (0.125, 0.375)


def lattice_offset(cfg: SPHConfig) -> float:
    """The lattice's site offset ``o`` (sites at ``(i + o) dx``): :data:`STAGGERED_OFFSET` in
    an array with the fitted walls, else 1/2. Only with ``wall_condition = "surface"``: the
    paper's condition puts its no-slip at the wall particles, not on the surface, so the
    phase of the surface against the lattice is not what sets its error."""
    if cfg.geometry != "array" or cfg.wall_condition != "surface":
        return 0.5
    return STAGGERED_OFFSET


def lattice_offsets(cfg: SPHConfig) -> tuple[float, ...]:
    """The offsets of the lattices a run steps: :data:`PAIR_OFFSETS` for a paired run, else
    the one of :func:`lattice_offset`."""
    return PAIR_OFFSETS if cfg.lattice_pair else (lattice_offset(cfg),)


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


def build_geometry(cfg: SPHConfig, offset: float | None = None) -> Geometry:
    """Lay the lattice, classify sites as fluid / wall / empty and return the particles;
    ``offset``: the lattice's site offset (default :func:`lattice_offset`; a paired run's
    members pass theirs, :data:`PAIR_OFFSETS`)."""
    cfg.validate()
    dx = cfg.dx_effective
    h = cfg.h
    depth = cfg.wall_depth_factor * h
    d = _domain(cfg)
    Nx, Ny, Lx, Ly, gtype, gp = d.Nx, d.Ny, d.Lx, d.Ly, d.gtype, d.gparams
    if min(Lx, Ly) < 3.0 * h * (1.0 + cfg.skin_factor):
        raise ValueError(f"domain {Lx:.3g} x {Ly:.3g} m is smaller than 3 kernel supports "
                         f"({3 * h:.3g} m): refine dx or enlarge the domain")
    if offset is None:
        offset = lattice_offset(cfg)
    ii, jj = np.meshgrid(np.arange(Nx), np.arange(Ny), indexing="xy")
    xs = ((ii + offset) * dx).ravel()
    ys = ((jj + offset) * dx).ravel()
    sd = np.array([signed_distance(float(a), float(b), gtype, gp) for a, b in zip(xs, ys)])
    fluid = sd > 1e-9 * dx  # a site on the surface is wall
    wall = (~fluid) & (sd > -depth)
    keep = fluid | wall
    kind = np.where(fluid, KIND_FLUID, KIND_WALL).astype(np.int8)[keep]
    return Geometry(x=xs[keep].copy(), y=ys[keep].copy(), kind=kind, Lx=Lx, Ly=Ly, dx=dx, h=h,
                    gtype=gtype, gparams=gp, porosity_geometric=d.porosity,
                    n_fluid=int(fluid.sum()), n_wall=int(wall.sum()), lattice_offset=offset)
