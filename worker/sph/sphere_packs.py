"""Periodic packs of spheres, the geometry of 3-D pore-scale runs (issue 17, item 2).

A pack is a periodic cube of side ``L`` holding spheres (centres and radii, in m or any unit).

* :func:`cubic_array`: one unit cell of a simple-cubic (1 sphere), body-centred (2) or
  face-centred (4) cubic array at a given solid fraction ``c`` (the arrays Zick and Homsy
  1982 tabulate the drag of); refused past the touching limit of the lattice.
* :func:`random_pack`: beads with radii drawn uniformly from ``[r_min, r_max]`` (the slim
  tube's 150-170 um beads) at a target porosity, seeded and reproducible. The algorithm,
  our own and documented here:

  1. *Loose placement.* The cube is sized so that the beads' own volume is the solid
     fraction ``c_0 = min(1 - porosity, C_RIGID)``, and the centres are drawn uniformly.
  2. *Collective rearrangement* (after Jodrey and Tory 1985): every overlapping pair is
     pushed apart along its line of centres by half the overlap each (periodic minimum
     image), sweep after sweep, until no overlap exceeds ``OVERLAP_TOL`` of the smaller
     radius. At ``c_0 <= C_RIGID = 0.58``, below random close packing (about 0.64 for
     near-equal spheres), this converges in a few hundred sweeps.
  3. *Consolidation* (only for a porosity below ``1 - C_RIGID``): rigid beads of a narrow
     size distribution cannot pack below a porosity of about 0.36, and the tube's 0.27
     means its beads are compacted or their contacts filled. The pack represents that as
     the grain-consolidation model of Roberts and Schwartz (1985): all radii grow by one
     common factor, overlaps allowed, found by bisection so that the pore fraction of the
     union of spheres (on a voxel grid of ``resolution`` cells a side) is the target.

The pore fraction is the voxel count outside every sphere; :meth:`SpherePack.signed_distance`
is the distance to the nearest sphere surface (> 0 in the pore), exact outside the union.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from worker.sph.sphere_array_drag import SPHERES_PER_CUBE, array_permeability

LATTICES = {"sc": np.array([[0.5, 0.5, 0.5]]),
            "bcc": np.array([[0.25, 0.25, 0.25], [0.75, 0.75, 0.75]]),
            "fcc": np.array([[0.25, 0.25, 0.25], [0.75, 0.75, 0.25],
                             [0.75, 0.25, 0.75], [0.25, 0.75, 0.75]])}
#: Largest solid fraction of each lattice: its spheres touch (pi/6, sqrt(3) pi/8, sqrt(2) pi/6).
TOUCHING = {"sc": math.pi / 6, "bcc": math.sqrt(3) * math.pi / 8, "fcc": math.sqrt(2) * math.pi / 6}
#: Nearest-neighbour distance of each lattice over the conventional cube side.
NEAREST_NEIGHBOUR = {"sc": 1.0, "bcc": math.sqrt(3) / 2, "fcc": 1 / math.sqrt(2)}
#: Solid fraction up to which rigid random beads are placed without overlap (step 2).
C_RIGID = 0.58
#: Largest overlap left after rearrangement, as a fraction of the smaller radius.
OVERLAP_TOL = 1e-3


@dataclass(frozen=True)
class SpherePack:
    """Spheres in a periodic cube of side ``L``: ``centres`` (N x 3, in [0, L)), ``radii`` (N)."""

    L: float
    centres: np.ndarray
    radii: np.ndarray
    kind: str

    def solid_volume_fraction(self) -> float:
        """The spheres' own volume over the cube's (the solid fraction if none overlap)."""
        return float((4.0 / 3.0) * math.pi * np.sum(self.radii ** 3) / self.L ** 3)

    def estimated_permeability(self) -> float:
        """A first estimate of the permeability (m2 when the pack is in m), to size a run's
        drive: a cubic array's from the drag table (:mod:`worker.sph.sphere_array_drag`:
        Zick and Homsy for simple cubic, the project's Stokes reference for BCC and FCC),
        a random pack's by Kozeny-Carman with the grains' Sauter diameter."""
        c = self.solid_volume_fraction()
        if self.kind in SPHERES_PER_CUBE:
            return array_permeability(self.kind, c, self.L, float(self.radii[0]))
        phi = 1.0 - c
        d = float(2.0 * (self.radii ** 3).sum() / (self.radii ** 2).sum())
        return d * d * phi ** 3 / (180.0 * (1.0 - phi) ** 2)

    def narrowest_gap(self) -> float | None:
        """A cubic array's narrowest gap between spheres (nearest-neighbour distance less a
        diameter); None for a random pack, which has no single throat."""
        if self.kind not in NEAREST_NEIGHBOUR:
            return None
        return NEAREST_NEIGHBOUR[self.kind] * self.L - 2.0 * float(self.radii[0])

    def solid_mask(self, resolution: int) -> np.ndarray:
        """Voxels (``resolution`` a side, sampled at their centres) inside any sphere."""
        n = int(resolution)
        solid = np.zeros((n, n, n), dtype=np.bool_)
        _paint_spheres(np.ascontiguousarray(self.centres, dtype=float),
                       np.ascontiguousarray(self.radii, dtype=float), float(self.L), solid)
        return solid

    def porosity(self, resolution: int = 128) -> float:
        """Pore fraction of the cube on a voxel grid (overlaps counted once)."""
        return 1.0 - float(self.solid_mask(resolution).mean())

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance from each point (M x 3) to the nearest sphere surface, > 0 in the pore."""
        p = np.asarray(points, dtype=float)
        d = p[:, None, :] - self.centres[None, :, :]
        d -= self.L * np.round(d / self.L)
        return np.min(np.sqrt(np.sum(d * d, axis=2)) - self.radii[None, :], axis=1)

    def max_overlap(self) -> float:
        """The largest overlap of two spheres over the smaller radius (0 if none touch)."""
        d = self.centres[:, None, :] - self.centres[None, :, :]
        d -= self.L * np.round(d / self.L)
        dist = np.sqrt(np.sum(d * d, axis=2))
        gap = dist - (self.radii[:, None] + self.radii[None, :])
        np.fill_diagonal(gap, np.inf)
        small = np.minimum(self.radii[:, None], self.radii[None, :])
        return float(max(0.0, np.max(-gap / small)))


def cubic_array(lattice: str, solid_fraction: float, L: float = 1.0) -> SpherePack:
    """One unit cell (side ``L``) of a cubic array of equal spheres at ``solid_fraction``."""
    if lattice not in LATTICES:
        raise ValueError(f"lattice must be one of {sorted(LATTICES)}, got {lattice!r}")
    if not 0.0 < solid_fraction <= TOUCHING[lattice]:
        raise ValueError(f"solid_fraction of a {lattice} array must be in (0, "
                         f"{TOUCHING[lattice]:.4f}] (its spheres touch there), got {solid_fraction}")
    sites = LATTICES[lattice]
    a = (solid_fraction * L ** 3 / (len(sites) * 4.0 / 3.0 * math.pi)) ** (1.0 / 3.0)
    return SpherePack(L, sites * L, np.full(len(sites), a), lattice)


@njit(cache=True)
def _paint_spheres(centres: np.ndarray, radii: np.ndarray, L: float,
                   solid: np.ndarray) -> None:  # pragma: no cover - compiled
    """Set the voxels of ``solid`` (n^3, voxel centres ``(i + 0.5) L / n``) that lie within a
    sphere's radius of its centre, periodic images included."""
    n = solid.shape[0]
    h = L / n
    width = 2 * (int(math.ceil(radii.max() / h)) + 1) + 1     # the largest sphere's block
    off = np.empty((3, width))
    ind = np.empty((3, width), np.int64)
    for s in range(radii.size):
        r = radii[s]
        reach = int(math.ceil(r / h)) + 1
        m = 2 * reach + 1
        for k in range(3):
            i0 = int(math.floor(centres[s, k] / h))
            for a in range(m):
                ii = i0 - reach + a
                j = ii % n
                ind[k, a] = j
                off[k, a] = (j + 0.5) * h + (ii // n) * L - centres[s, k]
        r2 = r * r
        for a in range(m):
            ox2 = off[0, a] ** 2
            for b in range(m):
                oxy = ox2 + off[1, b] ** 2
                for c in range(m):
                    if oxy + off[2, c] ** 2 <= r2:
                        solid[ind[0, a], ind[1, b], ind[2, c]] = True


@njit(cache=True)
def _push_apart(centres: np.ndarray, radii: np.ndarray, L: float,
                push: np.ndarray) -> float:  # pragma: no cover - compiled
    """One sweep of the rearrangement: ``push`` gets each centre's displacement (half of
    every overlap, along the line of centres, from the positions at the sweep's start);
    returns the largest overlap over the smaller radius before the sweep (negative when no
    two beads overlap)."""
    n = radii.size
    worst = -np.inf
    for i in range(n):
        px = py = pz = 0.0
        for j in range(n):
            if j == i:
                continue
            dx = centres[i, 0] - centres[j, 0]
            dy = centres[i, 1] - centres[j, 1]
            dz = centres[i, 2] - centres[j, 2]
            dx -= L * np.round(dx / L)
            dy -= L * np.round(dy / L)
            dz -= L * np.round(dz / L)
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            overlap = radii[i] + radii[j] - dist
            worst = max(worst, overlap / min(radii[i], radii[j]))
            if overlap > 0.0:
                # 1.0001: a pair pushed exactly apart would touch again at round-off
                f = 0.5 * overlap * 1.0001 / max(dist, 1e-300)
                px += f * dx
                py += f * dy
                pz += f * dz
        push[i, 0] = px
        push[i, 1] = py
        push[i, 2] = pz
    return worst


def _rearrange(centres: np.ndarray, radii: np.ndarray, L: float, max_sweeps: int) -> None:
    """Push overlapping pairs apart (half the overlap each) until none exceeds OVERLAP_TOL."""
    push = np.empty_like(centres)
    for _ in range(max_sweeps):
        if _push_apart(centres, radii, L, push) <= OVERLAP_TOL:
            return
        centres += push
        np.mod(centres, L, out=centres)
    raise ValueError(f"n_beads: the beads did not separate in {max_sweeps} sweeps (fewer "
                     "beads, or a higher porosity)")


def random_pack(n_beads: int, r_min: float, r_max: float, porosity: float, seed: int,
                resolution: int = 128, max_sweeps: int = 5000) -> SpherePack:
    """A periodic random pack of ``n_beads`` beads at ``porosity`` (see the module docstring)."""
    if n_beads < 2:
        raise ValueError(f"n_beads must be >= 2, got {n_beads}")
    if not 0.0 < r_min <= r_max:
        raise ValueError(f"need 0 < r_min <= r_max, got {r_min}, {r_max}")
    if not 0.1 <= porosity < 1.0:
        raise ValueError(f"porosity must be in [0.1, 1), got {porosity}")
    rng = np.random.default_rng(seed)
    radii = rng.uniform(r_min, r_max, n_beads)
    c0 = min(1.0 - porosity, C_RIGID)
    L = float(((4.0 / 3.0) * math.pi * np.sum(radii ** 3) / c0) ** (1.0 / 3.0))
    if not (math.isfinite(L) and L > 0.0 and r_min / L > 0.0):
        raise ValueError(f"r_min: radii of {r_min:g}-{r_max:g} give a cube side of {L:g}, "
                         "outside floating point (the pack is scale-free: give them in m)")
    centres = rng.uniform(0.0, L, (n_beads, 3))
    _rearrange(centres, radii, L, max_sweeps)
    pack = SpherePack(L, centres, radii, "random")
    if 1.0 - porosity <= C_RIGID:
        return pack
    lo, hi = 1.0, 1.5                  # common growth factor of the radii (consolidation)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if SpherePack(L, centres, radii * mid, "random").porosity(resolution) > porosity:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-5:
            break
    return SpherePack(L, centres, radii * 0.5 * (lo + hi), "random")
