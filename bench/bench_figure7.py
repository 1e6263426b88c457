"""Time to the paper's Figure 7: the preset ``paper_figure7`` (S/dx = 60, four cells) on this machine.

    PYTHONPATH=. python bench/bench_figure7.py [--window 0.05] [--threads 2] [--full]

Default: runs the preset's first ``window`` S/U (spin-up and the start of injection, before
any deposit) twice in one process, at the Courant number of runs by groups
(``worker.sph.similarity.COURANT``) and at the solver's default 0.3 (the preset before the
change), and prints steps per second, particle-steps per second and the projected time of the
whole run (``t_end`` S/U, its ceiling, and 3.5 S/U, where steady mode stopped the coarse
runs). The projection leaves out what deposits add later in the run (the deposition rules on
a growing deposit, normals); ``--full`` runs the preset to its end and prints the real wall
time beside it. Each figure comes with the 1-minute load average: the machine is shared.
"""

from __future__ import annotations

import argparse
import os
import time

import numba

from worker.sph import run
from worker.sph.presets import PAPER_FIGURE7
from worker.sph.similarity import COURANT, SimilaritySpec


def window_rate(courant: float, window: float, threads: int) -> dict[str, float]:
    """Steps/s over the first ``window`` S/U of the preset at Courant number ``courant``."""
    spec = SimilaritySpec.from_dict({
        **PAPER_FIGURE7.to_dict(), "Cr": courant, "threads": threads,
        "spinup": min(PAPER_FIGURE7.spinup, window), "t_end": max(window - PAPER_FIGURE7.spinup, 1e-3),
        "snapshot_times": [], "stop_when_steady": False})
    cfg = spec.to_config()
    t0 = time.perf_counter()
    res = run(cfg)
    wall = time.perf_counter() - t0
    steps = res.summary["steps"]
    n = res.summary["geometry"]["n_total"]
    steps_per_unit = spec.time_scale / cfg.time_step()
    return {"Cr": courant, "steps": steps, "wall_s": wall, "steps_per_s": steps / wall,
            "particle_steps_per_s": steps * n / wall, "steps_per_unit": steps_per_unit,
            "n": n, "load": os.getloadavg()[0]}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--window", type=float, default=0.05, help="S/U measured per case")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--full", action="store_true", help="also run the preset to its end")
    args = parser.parse_args()
    numba.set_num_threads(args.threads)
    window_rate(COURANT, 0.002, args.threads)           # compile (or load the cache) first
    print(f"preset paper_figure7, {args.threads} threads, first {args.window} S/U per case")
    print("| Cr | particles | steps per S/U | steps/s | particle-steps/s | projected 4 S/U "
          "| projected 3.5 S/U | load avg |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for courant in (0.3, COURANT):
        r = window_rate(courant, args.window, args.threads)
        full = PAPER_FIGURE7.t_end + PAPER_FIGURE7.spinup
        proj = [(t * r["steps_per_unit"]) / r["steps_per_s"] / 60 for t in (full, 3.5 + PAPER_FIGURE7.spinup)]
        print(f"| {courant} | {r['n']} | {r['steps_per_unit']:.0f} | {r['steps_per_s']:.1f} | "
              f"{r['particle_steps_per_s']:.3g} | {proj[0]:.1f} min | {proj[1]:.1f} min | "
              f"{r['load']:.2f} |", flush=True)
    if args.full:
        spec = SimilaritySpec.from_dict({**PAPER_FIGURE7.to_dict(), "threads": args.threads,
                                         "snapshot_times": []})
        t0 = time.perf_counter()
        res = run(spec.to_config())
        wall = time.perf_counter() - t0
        s = res.summary
        t_stop = float(res.series["t_dimensionless"][-1])
        print(f"full run: {wall:.0f} s ({wall / 60:.1f} min), {s['steps']} steps to t U/S "
              f"{t_stop:.2f} (steady: {s['steady']['reached']}), "
              f"{s['particle_steps_per_second']:.3g} particle-steps/s, load avg "
              f"{os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
