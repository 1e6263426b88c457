"""3-D SPH permeability of cubic sphere arrays against Zick and Homsy (1982) and our own Stokes reference.

    PYTHONPATH=. NUMBA_NUM_THREADS=1 python validation/sph3d_zick_homsy.py \
        [--lattice sc] [--c 0.125] [--n 16 20 24] [--relax 20] [--tolerance 0.002] [key=value ...]

For each resolution ``L/dx`` runs :class:`worker.sph.solver3d.Solver3D` on one unit cell
(matched sound speed, body force for a superficial velocity of 0.005 c, i.e. a peak Mach
number ~0.01 and a sphere Reynolds number ~0.1, or less where ``g L / c^2`` would exceed
0.003) in steady mode (spread of K over the last quarter of the run below ``--tolerance``,
ceiling ``--relax`` viscous relaxation times ``K / (nu phi)`` or 30 acoustic crossings
``L / c``, whichever is longer), and prints Zick and Homsy's drag coefficient ``K_ZH = L^3 / (6 pi a K)``,
its error against the reference, the
observed order between consecutive resolutions, the steps, the wall time and the
throughput (particle-steps per second). ``key=value`` pairs override :class:`Config3D`
fields (numbers or strings).

The reference: for simple cubic, Zick and Homsy's table (4.292 at c = 0.125, 15.4 at 0.343,
42.1 at 0.5236); for body- and face-centred cubic arrays (and simple cubic at other
fractions), the method-of-fundamental-solutions drag of ``validation/stokes_sphere_arrays.py``
(its table where the fraction is in it, else solved with 800 sources, converged to ~1e-5
short of touching).
"""

from __future__ import annotations

import argparse
import math

from validation.stokes_sphere_arrays import reference_drag
from worker.sph.solver3d import (
    Config3D,
    Solver3D,
    build_geometry,
    matched_sound_speed,
    zick_homsy_drag,
)
from worker.sph.sphere_array_drag import ZICK_HOMSY_SC
from worker.sph.sphere_packs import LATTICES, TOUCHING

NU = 1.0e-6


def reference(lattice: str, c_solid: float) -> float:
    """The drag coefficient to compare with (module docstring)."""
    if lattice == "sc" and c_solid in ZICK_HOMSY_SC:
        return ZICK_HOMSY_SC[c_solid]
    return reference_drag(lattice, c_solid)


def run(n: int, lattice: str, c_solid: float, relax: float, tolerance: float, extra: dict,
        kzh_ref: float) -> dict:
    L = 1.0e-4
    dx = L / n
    c_geom = min(c_solid, TOUCHING[lattice])   # the table's 0.5236 is the touching pi / 6
    per_cell = len(LATTICES[lattice])
    a = (3 * c_geom / (4 * math.pi * per_cell)) ** (1 / 3) * L
    K_ref = L ** 3 / (6 * math.pi * a * kzh_ref * per_cell)
    t_relax = K_ref / (NU * (1 - c_geom))
    cfg = Config3D(geometry=lattice, solid_fraction=c_geom, L=L, dx=dx, g=1.0, t_end=1.0,
                   sample_every=10, stop_when_steady=True, steady_tolerance=tolerance, **extra)
    geom = build_geometry(cfg)
    c = cfg.c if cfg.c is not None else matched_sound_speed(cfg, geom)
    # superficial velocity 0.005 c, and g L / c^2 <= 0.003 (density variation)
    cfg.g = min(0.005 * c * NU / K_ref, 0.003 * c * c / L)
    cfg.t_end = max(relax * t_relax, 30 * L / c)   # dense arrays: the acoustic crossings
    s = Solver3D(cfg, geom)
    r = s.run()
    kzh = zick_homsy_drag(r.K_final, L, a) / per_cell
    return {"n": n, "a/dx": a / s.geom.dx, "particles": r.n_particles, "K_ZH": kzh,
            "err": kzh / kzh_ref - 1, "t/t_relax": r.t[-1] / t_relax,
            "steady": r.steady, "steps": r.steps, "wall": r.wall_time,
            "pps": r.particle_steps_per_s, "Ma": r.max_speed[-1] / s.c,
            "drho": r.max_density_error[-1], "fallbacks": r.bhat_fallbacks}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lattice", default="sc", choices=sorted(LATTICES))
    ap.add_argument("--c", type=float, default=0.125)
    ap.add_argument("--n", type=int, nargs="+", default=[16, 20, 24])
    ap.add_argument("--relax", type=float, default=20.0)
    ap.add_argument("--tolerance", type=float, default=0.002)
    ap.add_argument("overrides", nargs="*", help="Config3D field=value")
    args = ap.parse_args()
    extra: dict = {}
    for item in args.overrides:
        k, v = item.split("=", 1)
        try:
            extra[k] = float(v)
        except ValueError:
            extra[k] = v
    kzh_ref = reference(args.lattice, args.c)
    print(f"{args.lattice}, c = {args.c}, reference K_ZH = {kzh_ref:.6g}, {extra}")
    print("| L/dx | a/dx | particles | K_ZH | error | order | t / t_relax | steady | steps "
          "| wall s | particle-steps/s | Ma | max drho/rho |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    prev = None
    for n in args.n:
        row = run(n, args.lattice, args.c, args.relax, args.tolerance, extra, kzh_ref)
        order = ""
        if prev is not None and row["err"] * prev["err"] > 0:
            order = f"{math.log(abs(prev['err'] / row['err'])) / math.log(n / prev['n']):.2f}"
        print(f"| {n} | {row['a/dx']:.2f} | {row['particles']} | {row['K_ZH']:.4f} "
              f"| {100 * row['err']:+.2f} % | {order} | {row['t/t_relax']:.1f} | {row['steady']} "
              f"| {row['steps']} | {row['wall']:.1f} | {row['pps']:.3g} | {row['Ma']:.4f} "
              f"| {row['drho']:.2e} |", flush=True)
        prev = row


if __name__ == "__main__":
    main()
