"""Stokes drag of simple, body-centred and face-centred cubic arrays of spheres: a reference.

    PYTHONPATH=. python validation/stokes_sphere_arrays.py [--quick] [--lattice bcc ...] [--c 0.3 ...]

Prints the tables of ``docs/sph3d.md`` ("A Stokes reference for BCC and FCC arrays"): the
checks of the periodic Green's function, the convergence of the drag with the number of
sources, and Zick and Homsy's drag coefficient ``K_ZH = F / (6 pi mu a U)`` of each lattice at
the solid fractions asked for. Needs numpy and scipy only; nothing in ``worker/`` imports it
(it reads the worker's drag table, whose BCC and FCC entries it computed).

Why. Zick and Homsy (1982) tabulate BCC and FCC drags in the same paper as the simple-cubic
values the SPH solver is checked against, but those tables were not at hand, and no value
may be made up. This module computes the drag itself, by a method that shares nothing with
the SPH solver, and is checked against the simple-cubic values that are at hand (4.292 at
c = 0.125, 15.4 at 0.343) and against Hasimoto's (1959) dilute constant.

Problem. Rigid spheres of radius ``a``, one per primitive cell of the lattice (volume ``V``),
fluid moving through them with superficial velocity ``U e_x``. The velocity is written as
``u(x) = U e_x + 1/(8 pi mu) sum_j G(x - y_j) f_j``: point forces ``f_j`` at ``N`` sources
inside the sphere (on a concentric sphere of radius ``rho a``) and ``G`` the periodic
Stokeslet of the lattice (Hasimoto 1959), whose cell mean is zero and which carries the
uniform back force ``-sum f / V`` that stands for the mean pressure gradient. Outside the
sphere this is an exact Stokes solution for any ``f``; the ``f_j`` are chosen by least
squares so that ``u = 0`` at ``M = 2 N`` points on the sphere's surface (the method of
fundamental solutions: for a smooth surface the error falls geometrically with ``N``, as the
convergence table shows). Then the force balance gives ``F = -sum f_j`` per sphere, the mean
pressure gradient is ``F / V``, and ``K_ZH = F / (6 pi mu a U)``. ``U`` is the superficial
velocity: the cell mean of ``u`` is ``U`` by construction and, ``u`` being divergence-free,
its mean over the sphere's inside is ``(1/V) surface integral of (x - x_c) (u . n)``, which is
zero where ``u = 0`` on the surface; the residual's share of it is taken off (it is reported:
below 1e-6 at the table's resolutions).

Periodic Stokeslet. Ewald's splitting with Hasimoto's screening: with ``S = I/r + r r / r^3
= (I lap - grad grad) r``, the biharmonic ``r`` is split into ``r erfc(xi r) - exp(-xi^2 r^2)
/ (xi sqrt(pi))`` (summed over the lattice in real space) and the rest, whose transform is
``-8 pi / k^4 (1 + k^2 / 4 xi^2) exp(-k^2 / 4 xi^2)`` (summed over the reciprocal lattice,
``k = 0`` left out). This gives

    S_R(r) = I (erfc(xi r) / r - 2 xi / sqrt(pi) exp(-xi^2 r^2))
             + r^ r^ (erfc(xi r) / r + 2 xi / sqrt(pi) exp(-xi^2 r^2))
    S_F(k) = 8 pi (I - k^ k^) / k^2 (1 + k^2 / 4 xi^2) exp(-k^2 / 4 xi^2)

and ``G(x) = sum_n S_R(x + n) + (1/V) sum_{k != 0} S_F(k) cos(k . x)``. Both sums are cut
where their terms fall below 1e-14; the result does not depend on ``xi`` (checked to 1e-12).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.special import erfc

from worker.sph.sphere_array_drag import COMPUTED_BCC_FCC
from worker.sph.sphere_array_drag import ZICK_HOMSY_SC as ZICK_HOMSY_SC_TABLE
from worker.sph.sphere_packs import LATTICES, TOUCHING

#: Primitive lattice vectors (rows) of the cubic lattices, conventional cube side 1.
PRIMITIVE = {
    "sc": np.eye(3),
    "bcc": 0.5 * np.array([[-1.0, 1.0, 1.0], [1.0, -1.0, 1.0], [1.0, 1.0, -1.0]]),
    "fcc": 0.5 * np.array([[0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0]]),
}
#: Spheres per conventional cube.
PER_CUBE = {lattice: len(sites) for lattice, sites in LATTICES.items()}
#: Hasimoto's (1959) constant of the simple-cubic Stokeslet: the images slow a point force's
#: own position by ``2.837297 F / (6 pi mu L)``, so ``K_ZH = 1 / (1 - 1.7601 c^(1/3) + ...)``.
HASIMOTO_SC = 2.837297
#: Zick and Homsy (1982), simple cubic, short of touching: the values checked against.
ZICK_HOMSY_SC = {c: k for c, k in ZICK_HOMSY_SC_TABLE.items() if c < TOUCHING["sc"]}
#: ``K_ZH`` printed by :func:`main` (800 sources; 1,600 at c = 0.6): the digits shown are
#: converged (the last doubling changed them by at most 2e-5 relative; docs/sph3d.md). The
#: BCC and FCC entries are the worker's table (``worker/sph/sphere_array_drag.py``), which
#: sizes 3-D runs and reports their reference drag.
REFERENCE = {
    ("sc", 0.125): 4.291589, ("sc", 0.343): 15.39949, ("sc", 0.45): 28.0863,
    **{(lattice, c): k for lattice, table in COMPUTED_BCC_FCC.items() for c, k in table.items()},
}
#: Terms below this fraction of the leading one are cut from both Ewald sums.
EWALD_CUT = 1e-14


def sphere_points(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors (the Fibonacci lattice on the sphere)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def radius(lattice: str, c: float) -> float:
    """Sphere radius (conventional cube side 1) at solid fraction ``c``."""
    if not 0.0 < c < TOUCHING[lattice]:
        raise ValueError(f"c = {c}: {lattice} spheres overlap past c = {TOUCHING[lattice]:.4f}")
    return (3.0 * c / (4.0 * math.pi * PER_CUBE[lattice])) ** (1.0 / 3.0)


class PeriodicStokeslet:
    """The periodic Stokeslet ``G`` of a lattice, by Ewald summation (module docstring).

    ``matrix(X, Y)`` is the ``(3M, 3N)`` block matrix of ``G(x_i - y_j)``; separations must
    stay within ``reach`` of the origin (the real-space images are chosen for that)."""

    def __init__(self, lattice: str, reach: float, xi: float | None = None) -> None:
        self.A = PRIMITIVE[lattice]
        self.V = abs(float(np.linalg.det(self.A)))
        self.xi = xi if xi is not None else 4.0 / self.V ** (1.0 / 3.0)
        t = math.sqrt(-math.log(EWALD_CUT))                 # exp(-t^2) = cut
        r_cut = t / self.xi
        k_cut = 2.0 * self.xi * t
        self.images = self._lattice_points(self.A, r_cut + reach)
        B = 2.0 * math.pi * np.linalg.inv(self.A).T           # reciprocal vectors (rows)
        k = self._lattice_points(B, k_cut)
        k = k[np.linalg.norm(k, axis=1) > 0]
        # one of each pair +-k: the first non-zero component positive
        first = np.where(k[:, 0] != 0, k[:, 0], np.where(k[:, 1] != 0, k[:, 1], k[:, 2]))
        self.k = k[first > 0]
        k2 = np.einsum("ij,ij->i", self.k, self.k)
        q = k2 / (4.0 * self.xi ** 2)
        self.k_weight = 2.0 * 8.0 * math.pi * (1.0 + q) * np.exp(-q) / k2 / self.V
        self.k_hat = self.k / np.sqrt(k2)[:, None]

    @staticmethod
    def _lattice_points(A: np.ndarray, r: float) -> np.ndarray:
        """All ``m @ A`` (integer ``m``) within distance ``r`` of the origin."""
        m = int(math.ceil(r * np.linalg.norm(np.linalg.inv(A), axis=0).max())) + 1
        g = np.arange(-m, m + 1)
        M = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3).astype(float)
        P = M @ A
        return P[np.linalg.norm(P, axis=1) <= r]

    def _real(self, d: np.ndarray, out: np.ndarray) -> None:
        """Add ``S_R(d + n)`` over the images to ``out`` (``d``: (M, N, 3), out (M, 3, N, 3))."""
        xi = self.xi
        for n in self.images:
            e = d + n
            r = np.sqrt(np.einsum("ijk,ijk->ij", e, e))
            ec = erfc(xi * r) / r
            g = (2.0 * xi / math.sqrt(math.pi)) * np.exp(-(xi * r) ** 2)
            iso = ec - g
            rr = (ec + g) / (r * r)
            for a in range(3):
                out[:, a, :, a] += iso
                for b in range(3):
                    out[:, a, :, b] += rr * e[..., a] * e[..., b]

    def matrix(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """``(3M, 3N)`` matrix of ``G(x_i - y_j)``, row ``3 i + a``, column ``3 j + b``."""
        M, N = len(X), len(Y)
        out = np.zeros((M, 3, N, 3))
        self._real(X[:, None, :] - Y[None, :, :], out)
        px, py = X @ self.k.T, Y @ self.k.T
        cx, sx, cy, sy = np.cos(px), np.sin(px), np.cos(py), np.sin(py)
        for a in range(3):
            for b in range(a, 3):
                w = self.k_weight * ((a == b) - self.k_hat[:, a] * self.k_hat[:, b])
                blk = (cx * w) @ cy.T + (sx * w) @ sy.T
                out[:, a, :, b] += blk
                if b != a:
                    out[:, b, :, a] += blk
        return out.reshape(3 * M, 3 * N)

    def regular_part_at_origin(self) -> float:
        """``lim_{x -> 0} (G(x) - S(x))``, a multiple of ``I`` by cubic symmetry: its ``xx``."""
        tr = 0.0
        for n in self.images:
            r = float(np.linalg.norm(n))
            if r == 0.0:
                continue
            ec = math.erfc(self.xi * r) / r
            g = 2.0 * self.xi / math.sqrt(math.pi) * math.exp(-(self.xi * r) ** 2)
            tr += 3.0 * (ec - g) + (ec + g)                    # trace of S_R(n)
        tr += 3.0 * (-4.0 * self.xi / math.sqrt(math.pi))      # S_R(x) - S(x) at x -> 0
        tr += float(np.sum(self.k_weight * 2.0))               # trace of (I - k^ k^) = 2
        return tr / 3.0


@dataclass(frozen=True)
class Drag:
    """One solve: the drag coefficient and what says how well it is resolved."""

    lattice: str
    c: float
    sources: int
    K_ZH: float
    residual: float        # largest |u| on the surface (at the collocation points), over U
    u_inside: float        # the residual's share of the superficial velocity, over U
    wall_s: float


def drag(lattice: str, c: float, sources: int, rho: float = 0.5, xi: float | None = None,
         oversample: int = 2, conventional: bool = False) -> Drag:
    """Zick and Homsy's ``K_ZH`` of a ``lattice`` array at solid fraction ``c``, by the method
    of fundamental solutions with ``sources`` point forces on the sphere of radius ``rho a``
    and ``oversample * sources`` no-slip points on the surface (module docstring).

    ``conventional``: solve on the conventional cube instead (the simple-cubic Stokeslet,
    every sphere of the cube with its own sources), a check on the primitive-cell solve."""
    t0 = time.perf_counter()
    a = radius(lattice, c)
    centres = LATTICES[lattice] if conventional else np.zeros((1, 3))
    green = "sc" if conventional else lattice
    n_col = oversample * sources
    nrm = sphere_points(n_col)
    X = np.concatenate([x0 + a * nrm for x0 in centres])
    Y = np.concatenate([x0 + rho * a * sphere_points(sources) for x0 in centres])
    span = float(np.linalg.norm(centres[:, None] - centres[None], axis=-1).max())
    G = PeriodicStokeslet(green, reach=span + (1.0 + rho) * a, xi=xi).matrix(X, Y)
    rhs = np.tile([-8.0 * math.pi, 0.0, 0.0], len(X))      # mu = 1, U = 1
    f = np.linalg.lstsq(G, rhs, rcond=None)[0]
    u = ((G @ f - rhs) / (8.0 * math.pi)).reshape(-1, 3)   # velocity left on the surface
    V = abs(float(np.linalg.det(PRIMITIVE[green])))
    # superficial velocity: U minus the mean of u inside the spheres, (1/V) int x (u . n) dS
    u_n = np.einsum("ij,ij->i", u, np.tile(nrm, (len(centres), 1)))
    u_in = 4.0 * math.pi * a * a * float(np.sum(np.tile(a * nrm[:, 0], len(centres)) * u_n)) \
        / (n_col * V)
    F = -float(np.sum(f.reshape(-1, 3)[:, 0])) / len(centres)
    return Drag(lattice, c, sources, F / (6.0 * math.pi * a * (1.0 - u_in)),
                float(np.abs(u).max()), u_in, time.perf_counter() - t0)


def reference_drag(lattice: str, c: float, sources: int = 800) -> float:
    """``K_ZH`` from :data:`REFERENCE` where the fraction is in it, else solved."""
    if (lattice, c) in REFERENCE:
        return REFERENCE[(lattice, c)]
    return drag(lattice, c, sources).K_ZH


def dilute_constant(lattice: str) -> float:
    """``alpha`` of ``K_ZH = 1 / (1 - alpha c^(1/3) + O(c))`` from the Stokeslet's regular
    part: a small sphere sees the images' velocity ``C F / (8 pi mu)`` at its own centre."""
    C = PeriodicStokeslet(lattice, reach=0.0).regular_part_at_origin()
    return -0.75 * C * (3.0 / (4.0 * math.pi * PER_CUBE[lattice])) ** (1.0 / 3.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer sources (a few seconds a row)")
    ap.add_argument("--lattice", nargs="*", default=["sc", "bcc", "fcc"])
    ap.add_argument("--c", type=float, nargs="*")
    ap.add_argument("--rho", type=float, default=0.5)
    ap.add_argument("--sources", type=int, nargs="*", help="the refinement (default 200 400 800)")
    args = ap.parse_args()
    levels = args.sources or ((100, 200, 400) if args.quick else (200, 400, 800))

    print("## The periodic Stokeslet\n")
    print("| lattice | xi = 3 vs 6, max |dG| / max |G| | regular part at 0 | alpha (dilute) |")
    print("| --- | --- | --- | --- |")
    rng = np.random.default_rng(1)
    for lat in args.lattice:
        X, Y = rng.uniform(-0.3, 0.3, (20, 3)), rng.uniform(-0.3, 0.3, (20, 3))
        g3 = PeriodicStokeslet(lat, 1.1, xi=3.0).matrix(X, Y)
        g6 = PeriodicStokeslet(lat, 1.1, xi=6.0).matrix(X, Y)
        C = PeriodicStokeslet(lat, 0.0).regular_part_at_origin()
        print(f"| {lat} | {np.abs(g3 - g6).max() / np.abs(g3).max():.1e} | {C:.7f} | "
              f"{dilute_constant(lat):.5f} |")
    print(f"\n(simple cubic: Hasimoto's {HASIMOTO_SC} gives a regular part of "
          f"{-8 * HASIMOTO_SC / 6:.7f}.)\n")

    print("## K_ZH = F / (6 pi mu a U) by the number of sources\n")
    print("| lattice | c | a / (half the nearest-neighbour distance) | sources | K_ZH | change | "
          "surface |u| / U | wall s | Zick-Homsy |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    default_c = {"sc": (0.125, 0.343, 0.45), "bcc": (0.2, 0.4, 0.6), "fcc": (0.2, 0.4, 0.6)}
    for lat in args.lattice:
        for c in args.c or default_c[lat]:
            prev = None
            gap = (c / TOUCHING[lat]) ** (1.0 / 3.0)
            for n in levels:
                d = drag(lat, c, n, rho=args.rho)
                ch = "" if prev is None else f"{d.K_ZH / prev - 1:+.1e}"
                zh = ZICK_HOMSY_SC.get(c, "") if lat == "sc" else ""
                print(f"| {lat} | {c} | {gap:.3f} | {n} | {d.K_ZH:.7g} | {ch} | "
                      f"{d.residual:.1e} | {d.wall_s:.1f} | {zh} |", flush=True)
                prev = d.K_ZH


if __name__ == "__main__":
    main()
