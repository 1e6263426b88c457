"""Permeability of random bead packs: 3-D SPH, Kozeny-Carman and a pore network (issue 17).

    PYTHONPATH=. NUMBA_NUM_THREADS=1 python validation/pack_permeability.py \
        [--porosity 0.40 0.27] [--seeds 1 2 3] [--beads 30] [--spacings 30] [--voxels 120]
        [--cap 1.5] [--crevice 0.45] [--skip-sph] [--skip-pnm]

For each porosity and seed: the periodic pack of ``--beads`` beads of radius 75-85 um (the slim
tube's 150-170 um glass beads; below the rigid limit, porosity ~0.36, the beads are
consolidated, ``worker/sph/sphere_packs.py``), and its permeability three ways:

* **SPH**: :class:`worker.sph.solver3d.Solver3D` on the pack (``--spacings`` per cube side,
  the matched sound speed, a body force for a superficial velocity of 0.005 c or ``g L /
  c^2 = 0.003``, whichever is smaller, steady mode at 0.2 % with a ceiling of 30 acoustic
  crossings; the wedges where beads touch filled, ``--crevice``, and the wall extrapolation
  capped at ``--cap``: docs/sph3d.md says why);
* **Kozeny-Carman**: ``K = d^2 phi^3 / (180 (1 - phi)^2)`` with ``phi`` the voxel porosity and
  ``d`` the Sauter mean diameter of the (consolidated) grains, and with the bead diameter
  before consolidation (the lab's 160 um);
* **pore network** (needs ``openpnm`` and ``porespy``, the ``validation`` extra): the pack
  voxelised (``--voxels`` per side) and tiled 2 x 2 x 2, porespy's SNOW2 extraction, OpenPNM's
  Stokes flow between the x faces with cones-and-cylinders conduits on the inscribed
  diameters (the boundary pores widened to their throats so that they do not throttle them).
  On simple-cubic arrays the same recipe gives 0.64 (c = 0.125) and 0.81 (c = 0.343) of
  Zick and Homsy's K (``--check-sc``): a network model is an estimate to a factor, not a
  reference.

Reference for the tube: the measured K0 = 4.93e-12 m2 at porosity ~0.27 (spec, Table 1).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from worker.sph.simulation3d import config_3d, resolve_parameters_3d
from worker.sph.solver3d import Solver3D
from worker.sph.sphere_packs import SpherePack, cubic_array, random_pack

NU = 1.0e-6
MU = 1.0e-3
K0_TUBE = 4.93e-12         # m2, the slim tube's measured permeability
BEAD_D = 160e-6            # m, the tube's bead diameter (150-170 um)
R_MIN, R_MAX = 75e-6, 85e-6


def kozeny_carman(d: float, phi: float) -> float:
    """Carman's constant 180 for packed spheres of diameter ``d`` at porosity ``phi``."""
    return d * d * phi ** 3 / (180.0 * (1.0 - phi) ** 2)


def sauter_diameter(pack: SpherePack) -> float:
    return float(2.0 * (pack.radii ** 3).sum() / (pack.radii ** 2).sum())


def sph_permeability(porosity: float, seed: int, beads: int, spacings: int, cap: float,
                     crevice: float) -> dict:
    """The 3-D SPH steady K of the pack, sized as a service run is (worker/sph/run3d.py: a
    superficial velocity of 0.005 c on Kozeny-Carman's K, or g L / c^2 = 0.003), steady mode
    at 0.2 % with a ceiling of 30 acoustic crossings."""
    parameters = resolve_parameters_3d({
        "geometry": "random", "n_beads": beads, "r_min": R_MIN, "r_max": R_MAX,
        "porosity": porosity, "seed": seed, "spacings": spacings, "sample_every": 20,
        "stop_when_steady": True, "steady_tolerance": 0.002,
        "wall_extrapolation_cap": cap, "crevice_share": crevice})
    solver = Solver3D(config_3d(parameters))
    r = solver.run()
    return {"K": r.K_final, "particles": r.n_particles, "steady": r.steady, "steps": r.steps,
            "wall": r.wall_time, "pps": r.particle_steps_per_s,
            "drho": float(r.max_density_error.max()), "Ma": float(r.max_speed[-1] / solver.c),
            "porosity_sph": solver.geom.porosity_discrete}


def network_permeability(pore: np.ndarray, voxel: float, tiles: tuple[int, int, int] = (2, 2, 2)
                         ) -> tuple[float, int]:
    """OpenPNM's Stokes-flow K of the pore image (True = pore) and the network's pore count."""
    import logging

    import openpnm as op
    import porespy as ps

    logging.getLogger("openpnm").setLevel(logging.ERROR)
    im = np.tile(pore, tiles)
    snow = ps.networks.snow2(im, voxel_size=voxel, boundary_width=[3, 0, 0])
    pn = op.io.network_from_porespy(snow.network)
    pn = ps.networks.label_boundaries(pn)
    conns = pn["throat.conns"]
    pdia = pn["pore.inscribed_diameter"].copy()
    tdia = pn["throat.inscribed_diameter"]
    boundary = pn["pore.boundary"]
    for t, (p1, p2) in enumerate(conns):      # boundary pores are a few voxels thick
        for p in (p1, p2):
            if boundary[p]:
                pdia[p] = max(pdia[p], 1.01 * tdia[t])
    pn["pore.diameter"] = pdia
    pn["throat.diameter"] = np.minimum(tdia, 0.99 * pdia[conns].min(axis=1))
    models = op.models.collections.geometry.cones_and_cylinders
    for key in ("pore.seed", "pore.max_size", "pore.diameter", "throat.max_size",
                "throat.diameter"):
        models.pop(key, None)
    pn.add_model_collection(models)
    pn.regenerate_models()
    water = op.phase.Phase(network=pn)
    water["pore.viscosity"] = MU
    water.add_model_collection(op.models.collections.physics.basic)
    water.regenerate_models()
    flow = op.algorithms.StokesFlow(network=pn, phase=water)
    flow.set_value_BC(pores=pn.pores("xmin"), values=1.0)
    flow.set_value_BC(pores=pn.pores("xmax"), values=0.0)
    flow.run()
    Q = abs(float(flow.rate(pores=pn.pores("xmin"))[0]))
    nx, ny, nz = im.shape
    return Q * MU * (nx * voxel) / (ny * nz * voxel * voxel), int(pn.Np)


def check_sc(voxels: int) -> None:
    """The network recipe on simple-cubic arrays against Zick and Homsy."""
    table = {0.125: 4.292, 0.343: 15.4}
    for c, kzh in table.items():
        pack = cubic_array("sc", c, 1e-4)
        K_ref = pack.L ** 3 / (6 * math.pi * pack.radii[0] * kzh)
        K, _ = network_permeability(~pack.solid_mask(voxels // 2), pack.L / (voxels // 2),
                                    (4, 2, 2))
        print(f"simple cubic c = {c}: network K / Zick-Homsy K = {K / K_ref:.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--porosity", type=float, nargs="+", default=[0.40, 0.27])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--beads", type=int, default=30)
    ap.add_argument("--spacings", type=int, default=30, help="SPH spacings per cube side")
    ap.add_argument("--voxels", type=int, default=120, help="voxels per cube side (network)")
    ap.add_argument("--cap", type=float, default=1.5,
                    help="SPH wall_extrapolation_cap (3 diverges on consolidated packs)")
    ap.add_argument("--crevice", type=float, default=0.45, help="SPH crevice_share")
    ap.add_argument("--skip-sph", action="store_true")
    ap.add_argument("--skip-pnm", action="store_true")
    ap.add_argument("--check-sc", action="store_true")
    args = ap.parse_args()
    if args.check_sc:
        check_sc(args.voxels)
    print("| porosity | seed | L (um) | d Sauter (um) | K_KC (Sauter) | K_KC (160 um) | K_PNM | "
          "K_SPH | SPH particles, steps, wall s | K_SPH / K0 tube |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for phi in args.porosity:
        for seed in args.seeds:
            pack = random_pack(args.beads, R_MIN, R_MAX, phi, seed)
            pore = ~pack.solid_mask(args.voxels)
            p = float(pore.mean())
            d = sauter_diameter(pack)
            kc, kc_bead = kozeny_carman(d, p), kozeny_carman(BEAD_D, p)
            pnm = "-"
            if not args.skip_pnm:
                K_pnm, _ = network_permeability(pore, pack.L / args.voxels)
                pnm = f"{K_pnm:.3g}"
            sph, runinfo, ratio = "-", "-", "-"
            if not args.skip_sph:
                t0 = time.perf_counter()
                try:
                    r = sph_permeability(phi, seed, args.beads, args.spacings, args.cap,
                                         args.crevice)
                except FloatingPointError as exc:      # one diverged cell: report, go on
                    sph, runinfo = "-", f"{exc} ({time.perf_counter() - t0:.0f} s)"
                else:
                    sph = f"{r['K']:.3g}" + ("" if r["steady"] else " (not steady)")
                    runinfo = (f"{r['particles']}, {r['steps']}, "
                               f"{time.perf_counter() - t0:.0f} (drho {100 * r['drho']:.2f} %, "
                               f"Ma {r['Ma']:.3f}, porosity {r['porosity_sph']:.3f})")
                    ratio = f"{r['K'] / K0_TUBE:.2f}"
            print(f"| {p:.4f} | {seed} | {pack.L * 1e6:.0f} | {d * 1e6:.1f} | {kc:.3g} | "
                  f"{kc_bead:.3g} | {pnm} | {sph} | {runinfo} | {ratio} |", flush=True)


if __name__ == "__main__":
    main()
