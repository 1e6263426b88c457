"""SPH square-array permeability against the finite-element reference, by wall treatment.

    PYTHONPATH=. python validation/sph_walls.py [--n 60 120] [--c 0.1 0.3 ...] [--old]
        [--force-drive | --rate-drive] [--workers 2] [--h-factor 3]
        [--placement pair shipped cell nodes]
        [--tolerance 1e-5] [--scatter 4]

For each solid fraction ``c`` and resolution ``S/dx`` prints ``K_SPH / K_FE - 1`` with the
fitted treatment (``wall_condition = "surface"``, ``density_diffusion = "antuono"``)
and, with ``--old``, the paper's (``"paper"``, ``"molteni"``, the defaults), and the observed order between
consecutive resolutions. References: ``validation/stokes_fe.py`` (converged to ~1e-6; the
table is in docs/sph-validation.md).

How a run reaches its steady K: by default the steady-permeability recipe of
``examples/sph/steady_permeability.toml`` (velocity Verlet, a constant-rate drive at the
Darcy velocity the body force g = 1e-2 gives with the FE K, the sound speed at which the
acoustic step equals the viscous one, steady mode at ``--tolerance`` over the last quarter
(default 1e-5; the tables measured before 2026-12-24 used 1e-3, where the point at which a
run stops moves K by up to 0.07 %, as much as the S/dx = 120 errors being measured) with a
ceiling of ``10 K / (nu phi)``, at least 10 ms: in the narrow cells the acoustic crossing,
not the viscous relaxation, sets the controller's pace); the steady state is the same
discrete Stokes solution a constant force reaches, only sooner. ``--force-drive``: the
constant force with the solver's default integrator and c = 0.2 m/s, run for ``25 K / (nu
phi)``, at least 20 ms (before 2026-12-24: 10 and 10 ms, which left c = 0.3 at S/dx = 60
0.2 % short of its steady K; it is within 1e-5 of it by 18 ms, 21 K / (nu phi)). Either way
K is the mean of the last quarter of the series. By default fractions below
:data:`FORCE_BELOW` run under the force drive and the others under the recipe: in the wide
cells the recipe's rate drive has a slow closed-loop tail (docs/sph-validation.md,
"Placement scatter", point 5) and its runs end at the ceiling a few 0.01 % short, the size
of the errors there. ``--rate-drive``: the recipe at every fraction.

``--placement``: the lattice placements to run (default ``pair``): ``pair``
(``lattice_pair``: the mean of the lattices at ``(i + 1/8) dx`` and ``(i + 3/8) dx``, as the
steady-permeability preset runs), ``shipped`` (the solver's own choice for a single lattice,
``geometry.lattice_offset``: staggered, sites at ``(i + 1/4) dx``, with the fitted walls),
``cell`` (sites at cell centres, ``(i + 1/2) dx``) and ``nodes`` (sites at ``i dx``), the
two symmetric lattices (docs/sph-validation.md, "The staggered lattice", "The lattice pair").

``--scatter k``: instead of each ``S/dx = n`` alone, the spacing counts ``n - k ... n + k``
on each of the ``--placement`` lattices, so the error's spread over where the lattice falls
against the grain is seen beside its size; prints, per fraction and window, the mean,
standard deviation and range of ``K / K_FE - 1`` and the observed order of the mean between
windows (docs/sph-validation.md, "Placement scatter"; its tables ran ``--placement cell
nodes``, the two symmetric lattices).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

from worker.sph import SPHConfig, geometry, run

#: K / S^2 from validation/stokes_fe.py (Taylor-Hood P2/P1, n = 64, relative change < 2e-5).
K_FE = {0.1: 4.027110e-02, 0.15: 2.754798e-02, 0.2: 1.940731e-02, 0.25: 1.377132e-02,
        0.3: 9.719937e-03, 0.35: 6.759533e-03, 0.4: 4.589380e-03, 0.45: 3.009320e-03,
        0.5: 1.877765e-03, 0.50265: 1.828184e-03, 0.55: 1.090232e-03, 0.6: 5.670307e-04,
        0.65: 2.454073e-04}



def k_fe(c: float) -> float:
    """K / S^2 of the FE reference: the table above, else a fresh n = 64 solve (about 1 s;
    needs scikit-fem), so any fraction can be checked."""
    if c not in K_FE:
        from validation.stokes_fe import permeability

        K_FE[c] = permeability(c, 64)["K_S2"]
    return K_FE[c]


#: Site offsets of the placements ``--placement`` names (None: the solver's own choice).
PLACEMENTS = {"shipped": None, "pair": None, "cell": 0.5, "nodes": 0.0}
_SHIPPED_OFFSET = geometry.lattice_offset

#: Fractions below this run under the constant force unless ``--rate-drive`` (see above).
#: 0.53, not 0.5: at c = 0.5-0.51 the recipe's 10 ms ceiling still leaves K about 0.01 % off
#: the force drive's steady value, the size of the S/dx = 120 error, which pulls the pair's
#: order from 1.9-2.1 down to 1.5-1.6 (docs/sph-validation.md, "The lattice pair").
FORCE_BELOW = 0.53

NEW = {"wall_condition": "surface", "density_diffusion": "antuono"}
OLD = {"wall_condition": "paper", "density_diffusion": "molteni"}


def sph_permeability(c: float, n: int, S: float = 2.5e-4, force_drive: bool = False,
                     tolerance: float = 1e-3, **options) -> tuple[float, float, float, float]:
    """``(K / S^2, last-quarter spread, simulated s, wall s)`` of one run at fraction ``c``
    (``tolerance``: steady mode's; 1e-3 is what the scripts importing this were measured with)."""
    D = S * math.sqrt(4.0 * c / math.pi)
    t_relax = k_fe(c) * S * S / 1e-6 / (1.0 - c)
    recipe = {} if force_drive else {
        "integrator": "verlet", "drive": "rate", "U": k_fe(c) * S * S * 1e-2 / 1e-6,
        "stop_when_steady": True, "steady_tolerance": tolerance}
    cfg = SPHConfig(D=D, S=S, nx=1, ny=1, dx=S / n, deposition=False, inject=False,
                    t_end=max(2e-2, 25.0 * t_relax) if force_drive else max(1e-2, 10.0 * t_relax),
                    series_every=10, **recipe, **options)
    if not force_drive:
        cfg.c = 0.99 * cfg.matched_sound_speed()
    t0 = time.perf_counter()
    res = run(cfg)
    K = res.series["K"]
    last = K[3 * len(K) // 4:]
    return (float(last.mean()) / (S * S), float((last.max() - last.min()) / last.mean()),
            float(res.series["t"][-1]), time.perf_counter() - t0)


def _place(placement: str) -> None:
    """Make the geometry lay the lattice the ``placement`` names (in this process)."""
    offset = PLACEMENTS[placement]
    geometry.lattice_offset = _SHIPPED_OFFSET if offset is None else (lambda cfg: offset)


def _case(args: tuple[float, int, str, dict, bool, str, float]
          ) -> tuple[float, int, str, str, tuple]:
    c, n, name, opts, force, placement, tolerance = args
    _place(placement)
    if placement == "pair":
        opts = {**opts, "lattice_pair": True}
    result = sph_permeability(c, n, force_drive=force, tolerance=tolerance, **opts)
    print(f"  done: c {c}, S/dx {n}, {name}: K/K_FE - 1 = {100 * (result[0] / k_fe(c) - 1):+.3f} %"
          f" ({result[3]:.0f} s)", file=sys.stderr, flush=True)
    return c, n, name, placement, result


def observed_order(prev: tuple[int, float] | None, n: int, e: float) -> str:
    """The observed order from ``prev = (n0, e0)`` to ``(n, e)``, formatted ("" without)."""
    if prev is None or e == 0.0:
        return ""
    return f"{math.log(abs(prev[1] / e)) / math.log(n / prev[0]):.2f}"


def scatter_table(cs: list[float], ns: list[int], k: int, name: str, opts: dict,
                  force: Callable[[float], bool], tolerance: float, workers: int,
                  placements: list[str]) -> None:
    """The error's mean, spread and range over ``n - k ... n + k`` and the ``placements``."""
    cases = [(c, m, name, opts, force(c), p, tolerance) for c in cs for n in ns
             for m in range(n - k, n + k + 1) for p in placements]
    with ProcessPoolExecutor(workers) as pool:
        errors = {(c, m, placement): r[0] / k_fe(c) - 1.0
                  for c, m, _, placement, r in pool.map(_case, cases)}
    print("| c | S/dx window | runs | mean | std | min | max | order of the mean |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for c in cs:
        prev = None
        for n in ns:
            e = [v for (cc, m, _), v in errors.items() if cc == c and n - k <= m <= n + k]
            mean = sum(e) / len(e)
            std = math.sqrt(sum((v - mean) ** 2 for v in e) / len(e))
            print(f"| {c} | {n - k}-{n + k} | {len(e)} | {100 * mean:+.3f} % | {100 * std:.3f} % "
                  f"| {100 * min(e):+.3f} % | {100 * max(e):+.3f} % "
                  f"| {observed_order(prev, n, mean)} |", flush=True)
            prev = (n, mean)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, nargs="*", default=[60, 120])
    ap.add_argument("--c", type=float, nargs="*", default=[0.1, 0.3, 0.50265, 0.6, 0.65])
    ap.add_argument("--old", action="store_true", help="also the paper's wall treatment")
    ap.add_argument("--rate-drive", action="store_true",
                    help="the steady recipe (rate drive) at every fraction, wide cells too")
    ap.add_argument("--force-drive", action="store_true",
                    help="constant force for 25 K/(nu phi), at least 20 ms, at every fraction "
                         "(default: below FORCE_BELOW)")
    ap.add_argument("--workers", type=int, default=1, help="cases run side by side")
    ap.add_argument("--h-factor", type=float, default=None,
                    help="kernel radius h / dx instead of the solver's default 2.5")
    ap.add_argument("--placement", nargs="+", choices=sorted(PLACEMENTS), default=["pair"],
                    help="lattice placements to run (default: the pair, as the "
                    "steady-permeability preset runs; shipped: one staggered lattice)")
    ap.add_argument("--tolerance", type=float, default=1e-5,
                    help="steady mode's tolerance (the recipe's; default 1e-5)")
    ap.add_argument("--scatter", type=int, default=0, metavar="K",
                    help="S/dx = n - K ... n + K on the --placement lattices (mean, spread)")
    args = ap.parse_args()

    def force(c: float) -> bool:
        return args.force_drive or (not args.rate_drive and c < FORCE_BELOW)

    if args.scatter:
        scatter_table(args.c, args.n, args.scatter, "surface+antuono", NEW, force,
                      args.tolerance, args.workers, args.placement)
        return
    variants = [("surface+antuono", NEW)] + ([("paper+molteni", OLD)] if args.old else [])
    if args.h_factor:
        variants = [(f"{name}, h = {args.h_factor:g} dx", {**opts, "h_factor": args.h_factor})
                    for name, opts in variants]
    variants = [(name if placement == "shipped" else f"{name}, {placement}", opts, placement)
                for name, opts in variants for placement in args.placement]
    cases = [(c, n, name, opts, force(c), placement, args.tolerance) for c in args.c
             for name, opts, placement in variants for n in args.n]
    with ProcessPoolExecutor(args.workers) as pool:
        results = {(c, n, name): r for c, n, name, _, r in pool.map(_case, cases)}
    print("| c | treatment | drive | S/dx | K / S^2 | K / K_FE - 1 | spread | simulated ms | wall s "
          "| order |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for c in args.c:
        for name, _, _ in variants:
            prev = None
            for n in args.n:
                k, sp, t, w = results[(c, n, name)]
                e = k / k_fe(c) - 1.0
                drive = "force" if force(c) else "rate"
                print(f"| {c} | {name} | {drive} | {n} | {k:.5e} | {100 * e:+.3f} % | {100 * sp:.3f} % | "
                      f"{1e3 * t:.2f} | {w:.1f} | {observed_order(prev, n, e)} |", flush=True)
                prev = (n, e)

if __name__ == "__main__":
    main()
