"""Time to answer: wall time to K within 1 % on the Morris lattice, and the deposition demo.

    PYTHONPATH=. python bench/bench_time_to_answer.py [--quick] [--skip-demo] [--n 100]

Morris lattice (Morris, Fox and Zhu 1997; D/S = 0.4, c = 0.1257): one periodic cell at
S/dx = 100 (9,037 particles), body-force drive, the project's default fluid (rho0 = 1e3,
mu = 1e-3, c = 0.2, S = 2.5e-4). Reference K / S^2 = 0.0329482 from
validation/stokes_fe.py (Taylor-Hood P2/P1, n = 64, converged to 1e-6). The run samples K
every 10 steps with the wall clock; "time to 1 %" is the wall time of the first sample
after which every sample to the end of the run (t_max) stays within 1 % of the reference
("never" if the run ends outside). Compilation is done before the clock starts.

Variants, side by side, each on 1 and 2 threads:

* ``before``: the solver as it stood before issue 12's work on speed: the paper's wall
  condition (11), Molteni's delta-SPH, the midpoint integrator (two passes a step), a
  constant body force and the default c = 0.2 m/s.
* ``after``: the steady-permeability recipe of ``examples/sph/steady_permeability.toml``:
  the fitted second-order wall, Antuono's delta-SPH, velocity Verlet (one pass), a
  constant-rate drive holding the Darcy velocity the force of ``before`` gives (taken from
  the reference K, so both runs aim at the same flow), and the sound speed at which the
  acoustic step equals the viscous one (``SPHConfig.matched_sound_speed``, less 1 %: the
  largest c that costs no steps, which moves the acoustic modes far above the flow's own
  time scale).
* ``after, pair``: the same on two lattices at once (``lattice_pair``, as the preset and the
  example file run it): K is the mean of the lattices offset dx/8 and 3dx/8, at twice the
  particles.

Then the deposition demo (``examples/sph/deposition_demo.toml``) before (the midpoint
integrator at Courant 0.3 with the rules every step, as the file stood) and as shipped
(velocity Verlet at Courant 0.5, the rules every 4 steps), one thread. Each case runs in
its own process so the thread count is its own.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

K_REF_MORRIS = 0.0329482   # K / S^2 at D / S = 0.4 (validation/stokes_fe.py)

S = 2.5e-4            # the cell (m) and the project's default fluid
NU = 1e-6
G = 1e-2

VARIANTS = {
    "before": {"wall_condition": "paper", "density_diffusion": "molteni",
               "integrator": "midpoint"},
    "after": {"wall_condition": "surface", "density_diffusion": "antuono",
              "integrator": "verlet", "drive": "rate", "U": K_REF_MORRIS * S * S * G / NU,
              "c_matched": True},
}
VARIANTS["after, pair"] = {**VARIANTS["after"], "lattice_pair": True}
DEMO_VARIANTS = {
    "before": {"integrator": "midpoint", "Cr": 0.3, "deposition_every": 1},
    "shipped": {},
}

CHILD = r"""
import json, math, sys, time
import numba
from worker.sph.config import SPHConfig
from worker.sph.geometry import build_geometry, lattice_offsets
from worker.sph.integrator import Solver, State
args = json.loads(sys.argv[1])
numba.set_num_threads(args["threads"])
S = args["S"]
def make(n):
    opts = dict(args["options"])
    matched = opts.pop("c_matched", False)
    cfg = SPHConfig(D=0.4 * S, S=S, nx=1, ny=1, dx=S / n, deposition=False, inject=False,
                    t_end=1.0, **opts)
    if matched:
        cfg.c = 0.99 * cfg.matched_sound_speed()
    solvers = []
    for offset in lattice_offsets(cfg):     # two with lattice_pair: K is their mean
        g = build_geometry(cfg, offset)
        solvers.append(Solver(cfg, g, State.initial(cfg, g)))
    return cfg, solvers
cfg, solvers = make(20)       # compile (or load from the cache) on a small case first
for _ in range(3):
    for s in solvers:
        s.step()
cfg, solvers = make(args["n"])
ref = args["K_ref"] * S * S
dt = solvers[0].dt
n_steps = math.ceil(args["t_max"] / dt)
t0 = time.perf_counter()
samples = []
for k in range(1, n_steps + 1):
    for s in solvers:
        s.step()
    if k % 10 == 0:
        K = sum(s.superficial_velocity() * cfg.mu / (cfg.rho0 * s.drive.g)
                for s in solvers) / len(solvers)
        samples.append((time.perf_counter() - t0, k * dt, K / ref - 1.0))
wall = time.perf_counter() - t0
reached = None
for i in range(len(samples) - 1, -1, -1):
    if abs(samples[i][2]) > 0.01:
        break
    reached = samples[i]
print(json.dumps({"n": sum(s.geom.n_total for s in solvers), "threads": args["threads"],
                  "dt": dt, "steps": n_steps,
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
print(json.dumps({"wall_s": wall, "steps": res.summary["steps"], "dt": cfg.time_step(),
                  "K_final_over_init": float(res.series["K_ratio"][-1]),
                  "deposits": res.summary["deposits"]}))
"""


def child(code: str, args: dict, tree: str | None = None) -> dict:
    """Run ``code`` in its own process (its own thread count); ``tree``: import the solver
    from that checkout instead of this one (the code as it was, for a before/after)."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(args.get("threads", 1)))
    if tree:
        env["PYTHONPATH"] = tree
    out = subprocess.run([sys.executable, "-c", code, json.dumps(args)], env=env, check=True,
                         capture_output=True, text=True, cwd=tree)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="S/dx = 50, demo 0.05 s")
    ap.add_argument("--skip-demo", action="store_true")
    ap.add_argument("--skip-morris", action="store_true")
    ap.add_argument("--baseline", metavar="TREE",
                    help="also run the demo with the solver of this checkout (e.g. a `git "
                         "worktree add` of an earlier commit), in the same run")
    ap.add_argument("--n", type=int, default=100, help="S/dx of the Morris lattice")
    ap.add_argument("--t-max", type=float, default=20e-3,
                    help="simulated time of 'before', s ('after': half of it)")
    ap.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    args = ap.parse_args()
    n = 50 if args.quick else args.n
    if not args.skip_morris:
        morris(args, n)
    if not args.skip_demo:
        demo(args)


def morris(args: argparse.Namespace, n: int) -> None:
    print(f"## Morris lattice (D/S = 0.4, S/dx = {n}), time to K within 1 % of the FE value\n")
    print("| treatment | threads | particles | dt (s) | steps to t_max | wall s (run) | "
          "time to 1 % (wall s) | simulated t at 1 % (ms) | final K error |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, options in VARIANTS.items():
        t_max = args.t_max if name == "before" else 0.5 * args.t_max
        for threads in args.threads:
            r = child(CHILD, {"n": n, "threads": threads, "options": options, "S": S,
                              "K_ref": K_REF_MORRIS, "t_max": t_max})
            reached = ("never" if r["reached_wall_s"] is None else f"{r['reached_wall_s']:.1f}")
            t_at = ("-" if r["reached_t"] is None else f"{1e3 * r['reached_t']:.2f}")
            print(f"| {name} | {threads} | {r['n']} | {r['dt']:.3g} | {r['steps']} | "
                  f"{r['wall_s']:.1f} | {reached} | {t_at} | {100 * r['final_error']:+.2f} % |",
                  flush=True)


def demo(args: argparse.Namespace) -> None:
    print("\n## Deposition demo (examples/sph/deposition_demo.toml), one thread\n")
    print("| solver | configuration | steps | dt (s) | wall s | K_final / K_init | deposits |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    trees = ([(args.baseline, f"baseline ({args.baseline})")] if args.baseline else []) + \
        [(None, "this checkout")]
    for tree, label in trees:
        for name, options in DEMO_VARIANTS.items():
            r = child(DEMO, {"options": options, "t_end": 0.05 if args.quick else None}, tree)
            print(f"| {label} | {name} | {r['steps']} | {r['dt']:.3g} | {r['wall_s']:.1f} | "
                  f"{r['K_final_over_init']:.4f} | {r['deposits']} |", flush=True)


if __name__ == "__main__":
    main()
