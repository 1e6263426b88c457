"""Time to a steady K on a bead pack of about 50,000 particles (issue 17 item 6: under 30 min).

    PYTHONPATH=. python bench/bench_pack_steady.py [--spacings 43] [--threads 1] [--seed 1]

The slim tube's pack: 8 beads of 150-170 um grown to porosity 0.27 (a consolidated random
pack, ``worker/sph/sphere_packs.py``), ``--spacings`` per cube side (43: about 51,000
particles), run as the service runs it (``worker/sph/simulation3d.py``: the drive and the
ceiling sized at submission, the crevice fill and the random pack's wall cap, steady mode at
0.2 %). Prints the particles, the steps to steady state, the wall time (compilation
excluded: a small pack is run first) and K.
"""

from __future__ import annotations

import argparse
import time

import numba

from worker.sph.simulation3d import config_3d, resolve_parameters_3d, run_3d
from worker.sph.solver3d import Solver3D

PACK = {"geometry": "random", "n_beads": 8, "r_min": 7.5e-5, "r_max": 8.5e-5, "porosity": 0.27,
        "stop_when_steady": True, "steady_tolerance": 0.002, "sample_every": 20}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--spacings", type=int, default=43)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    numba.set_num_threads(args.threads)
    warm = resolve_parameters_3d({**PACK, "seed": args.seed, "spacings": 12})
    warm["t_end"] = 20 * Solver3D(config_3d(warm)).dt
    run_3d(warm, threads=args.threads)   # compiles the kernels: 20 steps of a small pack
    parameters = resolve_parameters_3d({**PACK, "seed": args.seed, "spacings": args.spacings})
    t0 = time.perf_counter()
    result = run_3d(parameters, threads=args.threads, chunk_steps=200)
    wall = time.perf_counter() - t0
    s = result.summary
    print(f"pack: 8 beads, porosity 0.27, seed {args.seed}, {args.spacings} spacings per side, "
          f"{args.threads} thread(s)")
    print(f"particles {s['geometry']['n_particles']} (fluid {s['geometry']['n_fluid']}), "
          f"steps {s['steps']} of at most {s['n_steps']}, steady {s['steady']['reached']}")
    print(f"wall time to steady K: {wall:.0f} s ({wall / 60:.1f} min; target 30 min), "
          f"{s['particle_steps_per_second']:.3g} particle-steps/s")
    print(f"K = {s['K_final']:.4g} m2, max density variation {100 * s['max_density_error']:.2f} %")


if __name__ == "__main__":
    main()
