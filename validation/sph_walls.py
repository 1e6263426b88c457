"""SPH square-array permeability against the finite-element reference, by wall treatment.

    PYTHONPATH=. python validation/sph_walls.py [--n 60 120] [--c 0.1 0.3 ...] [--old]

For each solid fraction ``c`` and resolution ``S/dx`` prints ``K_SPH / K_FE - 1`` with the
second-order treatment (``wall_condition = "surface"``, ``density_diffusion = "antuono"``)
and, with ``--old``, the paper's (``"paper"``, ``"molteni"``, the defaults), and the observed order between
consecutive resolutions. References: ``validation/stokes_fe.py`` (converged to ~1e-6; the
table is in docs/sph-validation.md). Runs last ``10 K / (nu phi)`` (the slowest viscous
relaxation time; at least 10 ms, 6 decay times of the slowest acoustic mode,
nu (2 pi / S)^2 = 632 /s) and report the mean of the last quarter of the series.
"""

from __future__ import annotations

import argparse
import math
import time

from worker.sph import SPHConfig, run

#: K / S^2 from validation/stokes_fe.py (Taylor-Hood P2/P1, n = 64, relative change < 2e-5).
K_FE = {0.1: 4.027110e-02, 0.15: 2.754798e-02, 0.2: 1.940731e-02, 0.25: 1.377132e-02,
        0.3: 9.719937e-03, 0.35: 6.759533e-03, 0.4: 4.589380e-03, 0.45: 3.009320e-03,
        0.5: 1.877765e-03, 0.50265: 1.828184e-03, 0.55: 1.090232e-03, 0.6: 5.670307e-04,
        0.65: 2.454073e-04}

NEW = {"wall_condition": "surface", "density_diffusion": "antuono"}
OLD = {"wall_condition": "paper", "density_diffusion": "molteni"}


def sph_permeability(c: float, n: int, S: float = 2.5e-4, **options) -> tuple[float, float, float]:
    """``(K / S^2, last-quarter spread, wall s)`` of one run at solid fraction ``c``."""
    D = S * math.sqrt(4.0 * c / math.pi)
    t_end = max(1e-2, 10.0 * K_FE[c] * S * S / 1e-6 / (1.0 - c))
    cfg = SPHConfig(D=D, S=S, nx=1, ny=1, dx=S / n, deposition=False, inject=False,
                    t_end=t_end, series_every=10, **options)
    t0 = time.perf_counter()
    K = run(cfg).series["K"]
    last = K[3 * len(K) // 4:]
    return (float(last.mean()) / (S * S), float((last.max() - last.min()) / last.mean()),
            time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, nargs="*", default=[60, 120])
    ap.add_argument("--c", type=float, nargs="*", default=[0.1, 0.3, 0.50265, 0.6, 0.65])
    ap.add_argument("--old", action="store_true", help="also the paper's wall treatment")
    args = ap.parse_args()
    variants = [("surface+antuono", NEW)] + ([("paper+molteni", OLD)] if args.old else [])
    print("| c | treatment | S/dx | K / S^2 | K / K_FE - 1 | spread | wall s | order |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for c in args.c:
        for name, opts in variants:
            prev = None
            for n in args.n:
                k, sp, w = sph_permeability(c, n, **opts)
                e = k / K_FE[c] - 1.0
                order = ""
                if prev is not None and e != 0.0:
                    order = f"{math.log(abs(prev[1]) / abs(e)) / math.log(n / prev[0]):.2f}"
                print(f"| {c} | {name} | {n} | {k:.5e} | {100 * e:+.2f} % | {100 * sp:.2f} % | "
                      f"{w:.1f} | {order} |", flush=True)
                prev = (n, e)


if __name__ == "__main__":
    main()
