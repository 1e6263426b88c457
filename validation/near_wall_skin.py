"""A trial on the 2-D narrow throats, not adopted: fluid sites within a skin of the grain made walls.

    PYTHONPATH=. python validation/near_wall_skin.py --skin 0 0.35 0.45 --c 0.6 0.64 0.65 [--n 60]

At S/dx = 60 the square array's K is more than 2 % off for c = 0.637-0.65 with the fitted
walls (docs/sph-validation.md), and the error follows how close the outermost fluid particle
of the throat sits to the grain. This script lays the geometry as the solver does, then makes
every fluid site closer than ``skin`` dx to a grain a grain wall (it carries the wall fit at
its own, positive, depth), runs the steady recipe of ``validation/sph_walls.py`` and prints
K / K_FE - 1 as measured and with the moved particles' fitted flux counted (the rate drive
holds the fluid particles' flux alone, so without them K reads low). The treatment only
trades which lattice positions are bad (the table in docs/sph-validation.md), which is why
it is a script here and not a solver option.
"""

from __future__ import annotations

import argparse

import numpy as np

import worker.sph.geometry as geometry
import worker.sph.simulation as simulation
from validation.sph_walls import NEW, k_fe, sph_permeability
from worker.sph.kernel import KIND_FLUID, KIND_WALL

_build = geometry.build_geometry
_start = simulation._Run.start


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--skin", type=float, nargs="+", default=[0.0, 0.35, 0.45])
    ap.add_argument("--c", type=float, nargs="+", default=[0.6, 0.64, 0.65])
    ap.add_argument("--n", type=int, default=60)
    args = ap.parse_args()
    seen: dict = {}

    for skin in args.skin:
        def with_skin(cfg, skin=skin):
            g = _build(cfg)
            sd = np.array([geometry.signed_distance(float(a), float(b), g.gtype, g.gparams)
                           for a, b in zip(g.x, g.y, strict=True)])
            moved = (g.kind == KIND_FLUID) & (sd < skin * g.dx)
            g.kind[moved] = KIND_WALL
            seen["moved"] = moved
            return g

        def start(run):
            _start(run)
            seen["solver"] = run.solver

        simulation.build_geometry = with_skin
        simulation._Run.start = start
        for c in args.c:
            K, _spread, _t, wall = sph_permeability(c, args.n, **NEW)
            solver, moved = seen["solver"], seen["moved"]
            st = solver.state
            fluid = st.kind == KIND_FLUID
            q_fluid = float(np.sum(st.vx[fluid] * st.mass[fluid] / st.rho[fluid]))
            q_moved = float(np.sum(solver.vwx[moved] * st.mass[moved] / st.rho[moved]))
            counted = K * (1.0 + q_moved / q_fluid)
            print(f"skin {skin:g} dx, c {c:g}, S/dx {args.n}: {int(moved.sum())} sites moved; "
                  f"K/K_FE - 1 = {100 * (K / k_fe(c) - 1):+.2f} % as measured, "
                  f"{100 * (counted / k_fe(c) - 1):+.2f} % with their flux ({wall:.0f} s)",
                  flush=True)
    simulation.build_geometry = _build
    simulation._Run.start = _start


if __name__ == "__main__":
    main()
