"""3-D SPH solver benchmark (issue 17 item 6): throughput, memory and the parts of a step.

    PYTHONPATH=. python bench/bench_sph3d.py [--n 24 37] [--threads 1 2] [--steps 60]
        [--baseline TREE] [--repeat 2] [--parts-n 24] [--wall-condition surface]

Simple-cubic array at solid fraction c = 0.125 (``Config3D`` defaults: h = 2.5 dx, Antuono's
delta-SPH, shifting, the volume constraint, the matched sound speed), ``L / dx = n``:
n = 24 gives 13,344 particles, n = 37 about 49k; ``--wall-condition surface`` times the
second-order wall instead of the paper's. The body force gives a peak Mach number of
about 0.01 (the flow moves, so the neighbour list is checked every step and rebuilt when it
must be). Each case runs in its own process (its own thread count, ``NUMBA_NUM_THREADS``),
compiles on a small case first, then times ``--steps`` steps.

* particle-steps/s: ``n_total * steps / wall``;
* bytes per particle: the sum of ``nbytes`` of every numpy array the solver holds (its own,
  the state's, the neighbour list's), over ``n_total``;
* the parts of a step (one case, one thread): every numba kernel the solver module calls,
  timed by wrapping it, plus the neighbour-list update.

``--baseline TREE`` runs the same cases with the solver of another checkout (a ``git
worktree add`` of an earlier commit), alternating baseline and this checkout ``--repeat``
times, so that both see the same machine load. With ``--repeat`` above 1 a last table gives
each case's best and median, and the ratios of the bests.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys

CHILD = r"""
import json, sys, time
import numpy as np
import numba
args = json.loads(sys.argv[1])
numba.set_num_threads(args["threads"])
import worker.sph.solver3d as S3
from worker.sph.solver3d import Config3D, Solver3D

def make(n):
    L = 1e-4
    # g for a peak Mach ~0.01 at c = 0.125 (K_ZH 4.292): U_darcy ~ 0.003 c
    cfg = Config3D(geometry="sc", solid_fraction=0.125, L=L, spacings=n, g=1.0,
                   t_end=1.0, wall_condition=args["wall_condition"])
    s = Solver3D(cfg)
    K = L ** 3 / (6 * np.pi * s.geom.pack.radii[0] * 4.292)
    cfg.g = 0.003 * s.c * cfg.mu / (cfg.rho0 * K)
    return Solver3D(cfg)

s = make(12)                      # compile (or load from the cache) first
for _ in range(3):
    s.step()
s = make(args["n"])
for _ in range(3):
    s.step()
parts = {}
if args["parts"]:
    def timed(name, f):
        def g(*a, **k):
            t0 = time.perf_counter()
            r = f(*a, **k)
            parts[name] = parts.get(name, 0.0) + time.perf_counter() - t0
            return r
        return g
    for name in dir(S3):
        obj = getattr(S3, name)
        if hasattr(obj, "py_func"):
            setattr(S3, name, timed(name, obj))
    s.nlist.update = timed("nlist.update", s.nlist.update)
    s.nlist.build = timed("nlist.build", s.nlist.build)
t0 = time.perf_counter()
for _ in range(args["steps"]):
    s.step()
wall = time.perf_counter() - t0
nb = 0
seen = set()
for obj in (s, s.state, s.nlist):
    for v in vars(obj).values():
        if isinstance(v, np.ndarray) and id(v) not in seen:
            seen.add(id(v))
            nb += v.nbytes
n = s.geom.n_total
st = s.state
print(json.dumps({"n": n, "threads": args["threads"], "steps": args["steps"], "wall": wall,
                  "rate": n * args["steps"] / wall, "bytes": nb / n,
                  "builds": s.nlist.builds,
                  "parts": {k: v / args["steps"] for k, v in parts.items()},
                  "K": s.permeability(),
                  "checksum": float(np.abs(st.vx).sum() + np.abs(st.rho).sum())}))
"""


def child(args: dict, tree: str | None) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS=str(args["threads"]))
    if tree:
        env["PYTHONPATH"] = os.path.abspath(tree)
        cwd = os.path.abspath(tree)
    else:
        env["PYTHONPATH"] = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
        cwd = env["PYTHONPATH"]
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps(args)], env=env, check=True,
                         capture_output=True, text=True, cwd=cwd)
    return json.loads(out.stdout.strip().splitlines()[-1])


def print_best(rates: dict[tuple[str, int, int], list[float]], trees: list, ns: list[int],
               threads_list: list[int]) -> None:
    """The best and the median of each case's repeats. On a shared machine a run is only
    ever slowed by its neighbours, so the best is the closest to the code's own speed; the
    ratios (two threads to one, this checkout to the baseline) are of the bests."""
    print("\nBest and median of the repeats (particle-steps/s)\n")
    print("| solver | L/dx | threads | best | median | best / best of 1 thread | "
          "best / baseline's best |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for n in ns:
        for threads in threads_list:
            for _, label in trees:
                v = rates[(label, n, threads)]
                one = max(rates.get((label, n, 1), [math.nan]))
                base = max(rates.get(("baseline", n, threads), [math.nan]))
                print(f"| {label} | {n} | {threads} | {max(v):.3g} | "
                      f"{statistics.median(v):.3g} | {max(v) / one:.2f} | "
                      f"{max(v) / base:.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, nargs="*", default=[24, 37], help="L/dx of the cases")
    ap.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--baseline", metavar="TREE",
                    help="also run the cases with the solver of this checkout")
    ap.add_argument("--parts-n", type=int, default=24,
                    help="L/dx of the case whose step is split into parts (0: none)")
    ap.add_argument("--wall-condition", choices=["paper", "surface"], default="paper",
                    help="the grain walls' condition (Config3D.wall_condition)")
    args = ap.parse_args()
    trees = ([(args.baseline, "baseline")] if args.baseline else []) + [(None, "this")]
    print("| solver | L/dx | particles | threads | steps | wall s | particle-steps/s | "
          "bytes/particle | list builds | K |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    rates: dict[tuple[str, int, int], list[float]] = {}
    for _ in range(args.repeat):
        for n in args.n:
            for threads in args.threads:
                for tree, label in trees:
                    r = child({"n": n, "threads": threads, "steps": args.steps,
                               "parts": False, "wall_condition": args.wall_condition}, tree)
                    rates.setdefault((label, n, threads), []).append(r["rate"])
                    print(f"| {label} | {n} | {r['n']} | {threads} | {r['steps']} | "
                          f"{r['wall']:.2f} | {r['rate']:.3g} | {r['bytes']:.0f} | "
                          f"{r['builds']} | {r['K']:.6e} |", flush=True)
    if args.repeat > 1:
        print_best(rates, trees, args.n, args.threads)
    if args.parts_n:
        print(f"\nParts of a step, L/dx = {args.parts_n}, one thread (ms per step)\n")
        res = [(label, child({"n": args.parts_n, "threads": 1, "steps": args.steps,
                              "parts": True, "wall_condition": args.wall_condition}, tree))
               for tree, label in trees]
        names = sorted({k for _, r in res for k in r["parts"]})
        print("| part | " + " | ".join(label for label, _ in res) + " |")
        print("| --- |" + " --- |" * len(res))
        for k in names:
            print(f"| {k} | " + " | ".join(
                f"{1e3 * r['parts'][k]:.2f}" if k in r["parts"] else "-" for _, r in res) + " |")
        print("| whole step | " + " | ".join(
            f"{1e3 * r['wall'] / r['steps']:.2f}" for _, r in res) + " |")


if __name__ == "__main__":
    main()
