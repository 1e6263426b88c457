"""Finite-element Stokes reference for the square-array permeability (Taylor-Hood P2/P1).

    PYTHONPATH=. python validation/stokes_fe.py [--quick] [--c 0.5 ...]

Prints the tables of ``docs/sph-validation.md`` section 2a: the mesh convergence of ``K`` at
three solid fractions and ``K`` at solid fractions 0.10 ... 0.65, each converged to the digits
shown. Needs ``scikit-fem`` (the ``validation`` extra); nothing in ``worker/`` imports it.

Problem. Stokes flow through a square array of cylinders (radius ``a``, spacing ``S``, solid
fraction ``c = pi a^2 / S^2``) driven by a uniform body force ``f`` along x in the fluid:
``-mu lap u + grad p = rho f e_x``, ``div u = 0``, ``u`` and ``p`` periodic. Darcy's law with
the mean pressure gradient replaced by ``rho f`` (the same forcing: a uniform gradient acts on
the fluid as a uniform body force) gives ``K = mu U / (rho f)``, ``U`` the superficial
velocity (the cell-area mean of ``u``, zero in the solid).

Quarter cell. With the grain centred at the origin, the reflections ``x -> -x`` and
``y -> -y`` map solutions to solutions: ``(u, v, p)(x, y) -> (u, -v, -p)(-x, y)`` (Stokes
flow is reversible and the force is even in x) and ``(u, -v, p)(x, -y)``. By uniqueness ``u``
is even and ``v`` odd in x about ``x = 0`` and ``x = S/2`` (periodicity), ``p`` odd
(choosing its constant), and ``u``, ``p`` even, ``v`` odd in y about ``y = 0`` and ``y = S/2``.
So on the quarter cell ``[0, S/2]^2`` minus the quarter disc: ``v = 0`` on all four straight
sides, ``u = v = 0`` on the grain, and ``u`` free on the straight sides, where the weak form's
natural condition holds exactly (on ``x = const``: ``-du/dx + p = 0``, both terms zero; on
``y = const``: ``du/dy = 0``). The natural condition also fixes the pressure constant.

Discretisation. A structured mesh of the quarter cell: parameter ``t`` in ``[0, 2]`` runs
along the grain (angle ``t pi / 4``) and along the outer sides (``x = S/2`` for ``t <= 1``,
``y = S/2`` beyond), ``s`` in ``[0, 1]`` from the grain to the outer side; each point is the
blend ``(1 - s) grain(t) + s side(t)``. Triangles are quadratic (``MeshTri2``), their edge
nodes placed by the same map, so the grain's arc is represented to the element's order and
the isoparametric P2/P1 pair keeps its optimal rate. ``n`` elements along ``t`` and
``n/2`` along ``s``; refined by doubling ``n``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.sparse import bmat
from scipy.sparse.linalg import spsolve
from skfem import (
    Basis,
    ElementTriP1,
    ElementTriP2,
    ElementVector,
    LinearForm,
    MeshTri1,
    MeshTri2,
    asm,
    condense,
)
from skfem.models.general import divergence
from skfem.models.poisson import vector_laplace

#: Solid fractions of the table (0.65 is 83 % of close packing, pi/4 = 0.785).
FRACTIONS = (0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50, 0.50265, 0.55, 0.60, 0.65)


def _map(t: np.ndarray, s: np.ndarray, a: float, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Mesh parameters ``(t, s)`` to the quarter cell (grain radius ``a``, half-spacing ``L``)."""
    th = t * math.pi / 4.0
    gx, gy = a * np.cos(th), a * np.sin(th)
    ox = np.where(t <= 1.0, L, L * (2.0 - t))
    oy = np.where(t <= 1.0, L * t, L)
    return (1.0 - s) * gx + s * ox, (1.0 - s) * gy + s * oy


def quarter_cell_mesh(c: float, n: int, S: float = 1.0, grade: float = 1.0) -> MeshTri2:
    """Quadratic triangle mesh of the quarter cell at solid fraction ``c`` (``n`` even).

    ``grade > 1`` clusters the ``s`` lines toward the grain (``s = sigma^grade``)."""
    a = S * math.sqrt(c / math.pi)
    L = S / 2.0
    ns = max(2, n // 2)
    tt = np.linspace(0.0, 2.0, n + 1)
    ss = np.linspace(0.0, 1.0, ns + 1) ** grade
    T, Sg = np.meshgrid(tt, ss, indexing="ij")
    idx = np.arange((n + 1) * (ns + 1)).reshape(n + 1, ns + 1)
    tris = []
    for i in range(n):
        for j in range(ns):
            p00, p10, p01, p11 = idx[i, j], idx[i + 1, j], idx[i, j + 1], idx[i + 1, j + 1]
            # alternate the diagonal so the mesh has no preferred direction
            if (i + j) % 2 == 0:
                tris += [(p00, p10, p11), (p00, p11, p01)]
            else:
                tris += [(p00, p10, p01), (p10, p11, p01)]
    t_par = T.ravel()
    s_par = Sg.ravel()
    x, y = _map(t_par, s_par, a, L)
    m1 = MeshTri1(np.vstack([x, y]), np.array(tris, dtype=np.int64).T)
    m2 = MeshTri2.from_mesh(m1)
    # put the edge nodes where the map puts the parameter midpoint of each edge
    facets = m1.facets
    edge_dofs = m2.dofs.facet_dofs[0]
    tm = 0.5 * (t_par[facets[0]] + t_par[facets[1]])
    sm = 0.5 * (s_par[facets[0]] + s_par[facets[1]])
    ex, ey = _map(tm, sm, a, L)
    doflocs = m2.doflocs.copy()
    doflocs[0, edge_dofs] = ex
    doflocs[1, edge_dofs] = ey
    return MeshTri2(doflocs, m2.t)


def solve(c: float, n: int, grade: float = 1.0) -> tuple[Basis, np.ndarray, Basis, np.ndarray]:
    """The quarter-cell Stokes solution (units ``S = mu = rho f = 1``): velocity basis and
    dofs, pressure basis and dofs."""
    mesh = quarter_cell_mesh(c, n, grade=grade)
    eu = ElementVector(ElementTriP2())
    ub = Basis(mesh, eu, intorder=5)
    pb = ub.with_element(ElementTriP1())
    A = asm(vector_laplace, ub)
    B = -asm(divergence, ub, pb)
    f = asm(LinearForm(lambda v, w: v[0]), ub)
    K = bmat([[A, B.T], [B, None]], "csc")
    rhs = np.concatenate([f, np.zeros(pb.N)])
    L = 0.5
    tol = 1e-9

    def straight(xm):
        return ((np.abs(xm[0]) < tol) | (np.abs(xm[1]) < tol) | (np.abs(xm[0] - L) < tol)
                | (np.abs(xm[1] - L) < tol))

    fs = mesh.facets_satisfying(straight, boundaries_only=True)
    fg = np.setdiff1d(mesh.boundary_facets(), fs)      # the rest of the boundary: the grain
    assert fg.size == n and fs.size == n + 2 * max(2, n // 2), (fg.size, fs.size)
    D_grain = ub.get_dofs(fg).all()
    D_side = ub.get_dofs(fs).all(["u^2"])
    D = np.unique(np.concatenate([D_grain, D_side]))
    sol = np.zeros(K.shape[0])
    xs = spsolve(*condense(K, rhs, D=D)[:2])
    interior = np.setdiff1d(np.arange(K.shape[0]), D)
    sol[interior] = xs
    return ub, sol[: ub.N], pb, sol[ub.N:]


def permeability(c: float, n: int, grade: float = 1.0) -> dict[str, float]:
    """``K / S^2`` (and ``K / a^2``) of the square array at solid fraction ``c``, mesh ``n``.

    Units: ``S = mu = rho f = 1``, so ``K / S^2 = U = 4 int u`` over the quarter cell."""
    t0 = time.perf_counter()
    ub, u, pb, _ = solve(c, n, grade)
    a = math.sqrt(c / math.pi)
    L = 0.5
    K = ub.N + pb.N
    # U = (1 / L^2) int u_x over the quarter cell
    area_u = asm(LinearForm(lambda v, w: w["u"][0] * v), ub.with_element(ElementTriP1()),
                 u=ub.interpolate(u))
    Ux = float(area_u.sum()) / (L * L)
    KS2 = Ux
    return {"c": c, "n": n, "dofs": K, "K_S2": KS2, "K_a2": KS2 / (a * a),
            "wall_s": time.perf_counter() - t0}


def sangani_acrivos_dilute(c: float) -> float:
    """``K / a^2`` from Sangani and Acrivos' (1982) dilute expansion for the square array,
    ``F / (4 pi mu U) = 1 / (-ln(c)/2 - 0.738 + c - 0.887 c^2 + 2.038 c^3)`` with
    ``K = mu U S^2 / F`` (an asymptotic series: within 0.4 % of the FE values up to c = 0.15,
    1.5 % at 0.2, 13 % high at 0.3; a check of the FE solve at low c only)."""
    s = -0.5 * math.log(c) - 0.738 + c - 0.887 * c ** 2 + 2.038 * c ** 3
    return s / (4.0 * c)


def converged(c: float, n0: int = 8, levels: int = 4) -> tuple[list[dict], float, float]:
    """Meshes ``n0, 2 n0, ...``: the rows, the finest ``K / S^2`` and the observed order."""
    rows = [permeability(c, n0 * 2 ** k) for k in range(levels)]
    K = [r["K_S2"] for r in rows]
    p = math.log2(abs(K[-3] - K[-2]) / abs(K[-2] - K[-1])) if abs(K[-2] - K[-1]) > 0 else math.inf
    return rows, K[-1], p


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--c", type=float, nargs="*")
    args = ap.parse_args()
    levels = 3 if args.quick else 4     # n = 8 ... 64 (the convergence table: ... 128)
    print("## FE mesh convergence (K / S^2; n elements along the grain + outer side)\n")
    print("| c | n | dofs | K / S^2 | change from previous | wall s |")
    print("| --- | --- | --- | --- | --- | --- |")
    for c in (0.1, 0.5, 0.65):
        rows, _, p = converged(c, levels=levels + 1)
        prev = None
        for r in rows:
            ch = "" if prev is None else f"{r['K_S2'] - prev:+.3e}"
            print(f"| {c} | {r['n']} | {r['dofs']} | {r['K_S2']:.8e} | {ch} | {r['wall_s']:.1f} |")
            prev = r["K_S2"]
        print(f"| {c} | observed order | | {p:.2f} | | |", flush=True)
    print("\n## K vs solid fraction (finest of 4 meshes; digits shown are converged)\n")
    print("| c | D / S | K / S^2 | K / a^2 | last change (rel) | order | dilute S-A K / a^2 |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for c in args.c or FRACTIONS:
        rows, K, p = converged(c, levels=levels)
        rel = abs(rows[-1]["K_S2"] / rows[-2]["K_S2"] - 1)
        sa = sangani_acrivos_dilute(c) if c <= 0.3 else float("nan")
        print(f"| {c} | {2 * math.sqrt(c / math.pi):.5f} | {K:.6e} | {rows[-1]['K_a2']:.6e} | "
              f"{rel:.1e} | {p:.2f} | {sa:.5g} |", flush=True)


if __name__ == "__main__":
    main()
