"""Fine-resolution validation of the SPH solver; prints the tables of docs/sph-validation.md.

    PYTHONPATH=. python validation/sph_validation.py [--quick]

1. Plane Poiseuille flow (body force, 10/20/40 particles across): max error vs the parabola;
   and the time integrators' order in the start-up transient (20 across, t = 0.1 H^2/nu,
   dt, dt/2, dt/4 against dt/8).
2. Square-array Stokes permeability at the paper's geometry (c = 0.50265) against the
   spec's reference K = 1.143e-10 m2, at 40/60/80/120 spacings per cell (the paper: 60),
   with the series' last-quarter spread to show it levelled off; and at c = 0.5 against
   Sangani and Acrivos' K/a^2 = 0.01180, plus two other solid fractions beside Gebart's
   closed form (a sanity check only: it runs high near c = 0.5).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from worker.sph import SPHConfig, gebart_square, run
from worker.sph.kernel import KIND_FLUID

K_REF = 1.143e-10


def poiseuille(n: int) -> tuple[float, float]:
    H = 1.0e-4
    cfg = SPHConfig(geometry="channel", channel_width=H, channel_length=max(5e-5, 10 * H / n), dx=H / n,
                    deposition=False, inject=False, t_end=1.2 * H * H / 1e-6, series_every=500)
    t0 = time.perf_counter()
    st = run(cfg).state
    f = st.kind == KIND_FLUID
    ua = cfg.g / (2 * cfg.nu) * st.y[f] * (H - st.y[f])
    return float(np.abs(st.vx[f] - ua).max() / ua.max()), time.perf_counter() - t0


def time_order(integrator: str) -> list[float]:
    """Max |v(dt/k) - v(dt/8)| / u_max at t = 0.1 H^2/nu in the Poiseuille start-up, k = 1, 2, 4."""
    H = 1.0e-4
    vs = {}
    for k in (1, 2, 4, 8):
        cfg = SPHConfig(geometry="channel", channel_width=H, channel_length=5e-5, dx=H / 20,
                        deposition=False, inject=False, t_end=0.1 * H * H / 1e-6, series_every=10000,
                        integrator=integrator, shift_A=0.0)
        cfg.dt = cfg.time_step() / k
        st = run(cfg).state
        f = st.kind == KIND_FLUID
        vs[k] = st.vx[f][np.lexsort((st.x[f], st.y[f]))]
    umax = np.abs(vs[8]).max()
    return [float(np.abs(vs[k] - vs[8]).max() / umax) for k in (1, 2, 4)]


def permeability(n: int, D: float = 2.0e-4, S: float = 2.5e-4, t_end: float = 4e-3):
    cfg = SPHConfig(D=D, S=S, nx=1, ny=1, dx=S / n, deposition=False, inject=False,
                    t_end=t_end, series_every=10)
    t0 = time.perf_counter()
    res = run(cfg)
    K = res.series["K"]
    last = K[3 * len(K) // 4:]
    return (float(last.mean()), float((last.max() - last.min()) / last.mean()),
            res.summary["geometry"]["n_total"], time.perf_counter() - t0)


def main() -> None:
    quick = "--quick" in sys.argv
    print("## Plane Poiseuille (H = 1e-4 m, g = 1e-2, nu = 1e-6; run 1.2 H^2/nu)\n")
    print("| particles across | max error / u_max | wall s |")
    print("| --- | --- | --- |")
    for n in ((10, 20) if quick else (10, 20, 40)):
        e, w = poiseuille(n)
        print(f"| {n} | {100 * e:.3f} % | {w:.1f} |", flush=True)
    print("\n## Time integration, Poiseuille start-up (20 across, t = 0.1 H^2/nu, shifting off)\n")
    print("| integrator | error at dt | dt/2 | dt/4 (vs dt/8, / u_max) |")
    print("| --- | --- | --- | --- |")
    for integ in ("verlet", "midpoint"):
        e = time_order(integ)
        print(f"| {integ} | {e[0]:.3g} | {e[1]:.3g} | {e[2]:.3g} |", flush=True)
    print("\n## Square array, paper geometry (D = 2e-4, S = 2.5e-4, c = 0.50265)\n")
    print(f"Reference K = {K_REF:.4g} m2; Gebart {gebart_square(2e-4, 2.5e-4):.4g} m2.\n")
    print("| S/dx | across throat | particles | K (m2) | K / K_ref - 1 | last-quarter spread | wall s |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for n in ((40, 60) if quick else (40, 60, 80, 120)):
        K, spread, npart, w = permeability(n)
        print(f"| {n} | {0.2 * n:.0f} | {npart} | {K:.4g} | {100 * (K / K_REF - 1):+.2f} % | "
              f"{100 * spread:.2f} % | {w:.1f} |", flush=True)
    print("\n## Other solid fractions (S = 2.5e-4, S/dx = 80)\n")
    print("| c | D (m) | K / a^2 SPH | reference | source |")
    print("| --- | --- | --- | --- | --- |")
    for c, ref, src in ((0.5, 0.01180, "Sangani-Acrivos F/(mu U) = 532.55"),
                        (0.3, None, "Gebart (sanity only)"), (0.2, None, "Gebart (sanity only)")):
        S = 2.5e-4
        D = S * math.sqrt(4 * c / math.pi)
        K, _, _, _ = permeability(40 if quick else 80, D=D, S=S, t_end=6e-3)
        a2 = (D / 2) ** 2
        refv = ref if ref is not None else gebart_square(D, S) / a2
        print(f"| {c} | {D:.4g} | {K / a2:.5g} | {refv:.5g} ({100 * (K / a2 / refv - 1):+.1f} %) | {src} |",
              flush=True)


if __name__ == "__main__":
    main()
