"""Time to answer: wall time to K within 1 % on the Morris lattice, and the deposition demo.

    PYTHONPATH=. python bench/bench_time_to_answer.py [--quick] [--skip-demo] [--n 100]

Morris lattice (Morris, Fox and Zhu 1997; D/S = 0.4, c = 0.1257): one periodic cell at
S/dx = 100 (9,037 particles), body-force drive, the project's default fluid (rho0 = 1e3,
mu = 1e-3, c = 0.2, S = 2.5e-4). Reference K / S^2 = 0.0329482 from
validation/stokes_fe.py (Taylor-Hood P2/P1, n = 64, converged to 1e-6). The run samples K
every 10 steps with the wall clock; "time to 1 %" is the wall time of the first sample
after which every sample to the end of the run (t_max) stays within 1 % of the reference
("never" if the run ends outside). Compilation is done before the clock starts.

Variants, side by side: ``paper`` (the paper's wall condition (11) and the uncorrected
delta-SPH: the solver before issue 12), ``surface`` (the fitted second-order wall and
Antuono's delta-SPH), each on 1 and 2 threads. Then the deposition demo
(``examples/sph/deposition_demo.toml``) with each treatment, one thread. Each case runs
in its own process so the thread count is its own.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

K_REF_MORRIS = 0.0329482   # K / S^2 at D / S = 0.4 (validation/stokes_fe.py)

VARIANTS = {
    "paper": {"wall_condition": "paper", "density_diffusion": "molteni"},
    "surface": {"wall_condition": "surface", "density_diffusion": "antuono"},
}

CHILD = r"""
import json, math, sys, time
import numba
from worker.sph.config import SPHConfig
from worker.sph.geometry import build_geometry
from worker.sph.integrator import Solver, State
args = json.loads(sys.argv[1])
numba.set_num_threads(args["threads"])
S = 2.5e-4
def make(n):
    cfg = SPHConfig(D=0.4 * S, S=S, nx=1, ny=1, dx=S / n, deposition=False, inject=False,
                    t_end=1.0, **args["options"])
    g = build_geometry(cfg)
    return cfg, g, Solver(cfg, g, State.initial(cfg, g))
cfg, g, s = make(20)          # compile (or load from the cache) on a small case first
for _ in range(3):
    s.step()
cfg, g, s = make(args["n"])
ref = args["K_ref"] * S * S
n_steps = math.ceil(args["t_max"] / s.dt)
t0 = time.perf_counter()
samples = []
for k in range(1, n_steps + 1):
    s.step()
    if k % 10 == 0:
        K = s.superficial_velocity() * cfg.mu / (cfg.rho0 * cfg.g)
        samples.append((time.perf_counter() - t0, k * s.dt, K / ref - 1.0))
wall = time.perf_counter() - t0
reached = None
for i in range(len(samples) - 1, -1, -1):
    if abs(samples[i][2]) > 0.01:
        break
    reached = samples[i]
print(json.dumps({"n": g.n_total, "threads": args["threads"], "dt": s.dt, "steps": n_steps,
                  "wall_s": wall, "final_error": samples[-1][2],
                  "reached_wall_s": None if reached is None else reached[0],
                  "reached_t": None if reached is None else reached[1]}))
"""

DEMO = r"""
import json, sys, time
import numba
from worker.sph import SPHConfig, run
args = json.loads(sys.argv[1])
numba.set_num_threads(1)
cfg = SPHConfig.from_file("examples/sph/deposition_demo.toml")
for k, v in args["options"].items():
    setattr(cfg, k, v)
if args.get("t_end"):
    cfg.t_end = args["t_end"]
small = SPHConfig.from_dict({**cfg.to_dict(), "t_end": 1e-4, "spinup_time": 0.0})
run(small)                       # compile first
t0 = time.perf_counter()
res = run(cfg)
wall = time.perf_counter() - t0
K = res.series["K"]
print(json.dumps({"wall_s": wall, "steps": res.summary["steps"], "dt": cfg.time_step(),
                  "K_final_over_init": float(K[-1] / K[0]) if K[0] else None,
                  "deposits": res.summary["deposits"]}))
"""


def child(code: str, args: dict) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS=str(args.get("threads", 1)))
    out = subprocess.run([sys.executable, "-c", code, json.dumps(args)], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="S/dx = 50, demo 0.05 s")
    ap.add_argument("--skip-demo", action="store_true")
    ap.add_argument("--n", type=int, default=100, help="S/dx of the Morris lattice")
    ap.add_argument("--t-max", type=float, default=12e-3, help="simulated time, s")
    ap.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    args = ap.parse_args()
    n = 50 if args.quick else args.n
    print(f"## Morris lattice (D/S = 0.4, S/dx = {n}), time to K within 1 % of the FE value\n")
    print("| treatment | threads | particles | dt (s) | steps to t_max | wall s (run) | "
          "time to 1 % (wall s) | simulated t at 1 % (ms) | final K error |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, options in VARIANTS.items():
        for threads in args.threads:
            r = child(CHILD, {"n": n, "threads": threads, "options": options,
                              "K_ref": K_REF_MORRIS, "t_max": args.t_max})
            reached = ("never" if r["reached_wall_s"] is None else f"{r['reached_wall_s']:.1f}")
            t_at = ("-" if r["reached_t"] is None else f"{1e3 * r['reached_t']:.2f}")
            print(f"| {name} | {threads} | {r['n']} | {r['dt']:.3g} | {r['steps']} | "
                  f"{r['wall_s']:.1f} | {reached} | {t_at} | {100 * r['final_error']:+.2f} % |",
                  flush=True)
    if args.skip_demo:
        return
    print("\n## Deposition demo (examples/sph/deposition_demo.toml), one thread\n")
    print("| treatment | steps | dt (s) | wall s | K_final / K_init | deposits |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, options in VARIANTS.items():
        r = child(DEMO, {"options": options, "t_end": 0.05 if args.quick else None})
        print(f"| {name} | {r['steps']} | {r['dt']:.3g} | {r['wall_s']:.1f} | "
              f"{r['K_final_over_init']:.4f} | {r['deposits']} |", flush=True)


if __name__ == "__main__":
    main()
