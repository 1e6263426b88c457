"""A trial on the 2-D narrow throats, not adopted: particles laid in rings that follow the grain.

    PYTHONPATH=. python validation/conforming_rings.py --gap 0.5 0.9 --c 0.6 0.64 0.65 \
        [--n 60 120] [--channel]

With the fitted walls the square array's K at S/dx = 60 depends on where the lattice falls
across a narrow throat (docs/sph-validation.md, "Lattice registration" and "The staggered
lattice"), so an order read from two resolutions measures that placement. This script tests
whether a layout with no lattice across the throat removes the dependence: concentric rings
about the grain's centre, the first fluid ring ``gap`` ring spacings from the surface and
the first wall ring ``1 - gap`` below it, the ring spacing ``dr`` (about dx) chosen so that
the rings of neighbouring grains meet the cell's edge half a spacing apart, ``4 round(2 pi r
/ 4 dx)`` particles a ring (so the layout keeps the cell's mirror symmetries); the cell's
corners, outside the inscribed circle, keep the cell-centred lattice. Every particle's
volume is its share of its annulus (rings) or of the corners' area (lattice), and its mass
``rho0`` times that. The solver itself runs unchanged: its operators are consistent on any
particle set, and the fitted walls use the exact distance to the surface. Each case runs the
steady recipe of ``validation/sph_walls.py`` and prints K / K_FE - 1. (The table in
docs/sph-validation.md, "Third-order wall fit", was measured with the second-order wall fit
of that day; the script runs the solver as it is.)

``--channel``: the same gap in plane Poiseuille (rows at ``(k + gap) dr`` from each plate,
the spacing across chosen so the channel holds them): the largest velocity error against the
parabola after ``1.2 H^2 / nu``, to show the fitted wall itself is exact at any gap on a flat
plate.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import worker.sph.integrator as integrator
import worker.sph.simulation as simulation
from validation.sph_walls import NEW, k_fe, sph_permeability
from worker.sph import SPHConfig, run
from worker.sph.geometry import GEOM_ARRAY, GEOM_CHANNEL, Geometry
from worker.sph.kernel import KIND_FLUID, KIND_WALL

_build = simulation.build_geometry
_initial = integrator.State.initial


def _ring(radius: float, dx: float) -> tuple[np.ndarray, np.ndarray]:
    """Points of a ring about the origin, about ``dx`` apart, a multiple of four of them at
    half-step angles (so the ring is symmetric about both axes and both diagonals)."""
    count = max(4, 4 * round(2.0 * math.pi * radius / (4.0 * dx)))
    angle = (np.arange(count) + 0.5) * 2.0 * math.pi / count
    return radius * np.cos(angle), radius * np.sin(angle)


def ring_geometry(cfg: SPHConfig, gap: float) -> tuple[Geometry, np.ndarray]:
    """One cell of the square array laid in rings about its grain: the geometry and every
    particle's volume."""
    dx, h, S, R = cfg.dx_effective, cfg.h, cfg.S, 0.5 * cfg.D
    half = 0.5 * S - R
    rings = max(1, round(half / dx - gap + 0.5))
    dr = half / (rings - 0.5 + gap)   # the last fluid ring half a spacing inside the cell's edge
    xs, ys, kinds, vols = [], [], [], []

    def add(radius: float, kind: int) -> None:
        px, py = _ring(radius, dx)
        xs.append(px + 0.5 * S)
        ys.append(py + 0.5 * S)
        kinds.append(np.full(px.size, kind, np.int8))
        vols.append(np.full(px.size, 2.0 * math.pi * radius * dr / px.size))

    for k in range(rings):
        add(R + (k + gap) * dr, KIND_FLUID)
    depth = cfg.wall_depth_factor * h
    k = 0
    while (k + 1.0 - gap) * dr < depth and R - (k + 1.5 - gap) * dr > 0.0:
        add(R - (k + 1.0 - gap) * dr, KIND_WALL)
        k += 1
    n_cell = round(S / dx)
    ii, jj = np.meshgrid(np.arange(n_cell), np.arange(n_cell), indexing="xy")
    lx, ly = ((ii + 0.5) * S / n_cell).ravel(), ((jj + 0.5) * S / n_cell).ravel()
    corner = np.hypot(lx - 0.5 * S, ly - 0.5 * S) > 0.5 * S
    xs.append(lx[corner])
    ys.append(ly[corner])
    kinds.append(np.full(int(corner.sum()), KIND_FLUID, np.int8))
    vols.append(np.full(int(corner.sum()), (1.0 - 0.25 * math.pi) * S * S / max(1, corner.sum())))
    kind = np.concatenate(kinds)
    porosity = 1.0 - math.pi * R * R / (S * S)
    geom = Geometry(x=np.concatenate(xs) % S, y=np.concatenate(ys) % S, kind=kind, Lx=S, Ly=S,
                    dx=dx, h=h, gtype=GEOM_ARRAY, gparams=np.array([S, R]),
                    porosity_geometric=porosity, n_fluid=int((kind == KIND_FLUID).sum()),
                    n_wall=int((kind == KIND_WALL).sum()), lattice_offset=float("nan"))
    return geom, np.concatenate(vols)


def channel_geometry(cfg: SPHConfig, gap: float) -> tuple[Geometry, np.ndarray]:
    """Plane channel with its rows at ``(k + gap) dr`` from the lower plate and as far from the
    upper one, walls below each plate to the solver's depth."""
    dx, h, H = cfg.dx_effective, cfg.h, cfg.channel_width
    rows = round(H / dx)
    dr = H / (rows - 1 + 2.0 * gap)
    depth = cfg.wall_depth_factor * h
    n_wall = math.ceil(depth / dr - 1e-9)
    Ly = H + 2.0 * (n_wall + 1) * dr
    Nx = max(1, round(cfg.channel_length / dx))
    Lx = Nx * dx
    y_fluid = [(k + gap) * dr for k in range(rows)]
    y_wall = [y for k in range(n_wall + 1) for y in (H + (k + 1 - gap) * dr, Ly - (k + 1 - gap) * dr)
              if min(y - H, Ly - y) < depth]
    cols = (np.arange(Nx) + 0.5) * dx
    x = np.concatenate([np.repeat(cols, len(y_fluid)), np.repeat(cols, len(y_wall))])
    y = np.concatenate([np.tile(y_fluid, Nx), np.tile(y_wall, Nx)])
    kind = np.concatenate([np.full(Nx * len(y_fluid), KIND_FLUID, np.int8),
                           np.full(Nx * len(y_wall), KIND_WALL, np.int8)])
    geom = Geometry(x=x, y=y, kind=kind, Lx=Lx, Ly=Ly, dx=dx, h=h, gtype=GEOM_CHANNEL,
                    gparams=np.array([H, Ly]), porosity_geometric=H / Ly,
                    n_fluid=int((kind == KIND_FLUID).sum()), n_wall=int((kind == KIND_WALL).sum()),
                    lattice_offset=float("nan"))
    return geom, np.full(x.size, dx * dr)


def _lay_out(layout) -> None:
    """Make the runs of this process lay their particles by ``layout(cfg) -> (geom, volumes)``
    (None: the solver's own), with masses from those volumes."""
    if layout is None:
        simulation.build_geometry = _build
        integrator.State.initial = _initial
        return
    volumes: dict[int, np.ndarray] = {}

    def build(cfg):
        geom, vol = layout(cfg)
        volumes[id(geom)] = vol
        return geom

    def initial(cls, cfg, geom):
        state = _initial.__func__(cls, cfg, geom)
        state.mass = cfg.rho0 * volumes[id(geom)]
        return state

    simulation.build_geometry = build
    integrator.State.initial = classmethod(initial)


def poiseuille_error(gap: float, n: int, H: float = 1.0e-4) -> float:
    """Largest |u - u_Poiseuille| / u_max of the rows-at-``gap`` channel after 1.2 H^2 / nu."""
    _lay_out(lambda cfg: channel_geometry(cfg, gap))
    cfg = SPHConfig(geometry="channel", channel_width=H, channel_length=max(5e-5, 10 * H / n),
                    dx=H / n, deposition=False, inject=False, t_end=1.2 * H * H / 1e-6,
                    series_every=500, **NEW)
    st = run(cfg).state
    _lay_out(None)
    f = st.kind == KIND_FLUID
    exact = cfg.g / (2.0 * cfg.nu) * st.y[f] * (H - st.y[f])
    return float(np.abs(st.vx[f] - exact).max() / (cfg.g * H * H / (8.0 * cfg.nu)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gap", type=float, nargs="+", default=[0.5, 0.9])
    ap.add_argument("--c", type=float, nargs="+", default=[0.6, 0.64, 0.65])
    ap.add_argument("--n", type=int, nargs="+", default=[60, 120])
    ap.add_argument("--channel", action="store_true", help="plane Poiseuille at each gap instead")
    ap.add_argument("--tolerance", type=float, default=1e-5,
                    help="steady mode's tolerance (as validation/sph_walls.py's; default 1e-5)")
    args = ap.parse_args()
    for gap in args.gap:
        for n in args.n:
            if args.channel:
                print(f"channel, gap {gap:g} dr, {n} rows: max |u - u_P| / u_max = "
                      f"{poiseuille_error(gap, n):.2e}", flush=True)
                continue
            for c in args.c:
                t0 = time.perf_counter()
                _lay_out(lambda cfg, gap=gap: ring_geometry(cfg, gap))
                K = sph_permeability(c, n, tolerance=args.tolerance, **NEW)[0]
                _lay_out(None)
                print(f"rings, gap {gap:g} dr, c {c:g}, S/dx {n}: K/K_FE - 1 = "
                      f"{100 * (K / k_fe(c) - 1):+.2f} % ({time.perf_counter() - t0:.0f} s)",
                      flush=True)


if __name__ == "__main__":
    main()
