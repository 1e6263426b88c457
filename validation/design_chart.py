"""The design chart: K_fin/K_init and tau U/S of the Figure 7 groups over V_cr/U (and C_cr/C_in).

    PYTHONPATH=. python validation/design_chart.py [--resolution 30] [--nx 2]
                  [--vcr 0.25,0.5,1,1.67,2.5] [--ccr 0.5] [--t-end 4] [--workers 2]

Each point is the preset ``paper_figure7`` at the given resolution with V_cr/U scaled by
60 / resolution (the rule acts one spacing from a deposit: the value printed is the
preset-equivalent V_cr/U at S/dx = 60 beside the one run), fitted with (15). Prints a
markdown table for docs/sph-figure7.md; the same map is what ``POST /sweeps`` with
``base_groups`` and ``vary`` returns and ``#/sweeps/{id}`` draws.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from worker.sph import run
from worker.sph.postprocess import fit_single_cell
from worker.sph.presets import PAPER_FIGURE7
from worker.sph.similarity import SimilaritySpec
from worker.sph.simulation import RunUnstable


def point(args: tuple[float, float, float, float, int]) -> dict:
    resolution, vcr60, ccr, t_end, nx = args
    spec = SimilaritySpec.from_dict({
        **PAPER_FIGURE7.to_dict(), "S_over_dx": resolution, "t_end": t_end,
        "V_cr_over_U": vcr60 * PAPER_FIGURE7.S_over_dx / resolution, "C_cr_ratio": ccr,
        "snapshot_times": [], "series_every": 50, "threads": 1, "nx": nx})
    t0 = time.perf_counter()
    out = {"vcr60": vcr60, "vcr": spec.V_cr_over_U, "ccr": ccr}
    try:
        res = run(spec.to_config())
    except RunUnstable as exc:
        return {**out, "error": str(exc)[:120], "wall": time.perf_counter() - t0}
    s = res.series
    out["wall"] = time.perf_counter() - t0
    out["K_end"] = float(s["K_ratio"][-1])
    try:
        fit = fit_single_cell(s["t"], s["K_ratio"])
        v = {p["name"]: p["value"] for p in fit["parameters"]}
        out["K_fin"] = v["k_fin_ratio"]
        out["tau_star"] = v["tau"] / spec.time_scale
    except ValueError as exc:
        out["error"] = str(exc)[:120]
    onset = res.summary["cell_onset_times"][0]
    out["onset_star"] = None if onset is None else onset / spec.time_scale
    out["deposits"] = res.summary["deposits"]
    out["density"] = res.summary["max_density_error"]
    out["tracking"] = res.summary["drive"]["max_abs_tracking_error"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--resolution", type=float, default=30)
    parser.add_argument("--vcr", default="0.25,0.5,1,1.67,2.5")
    parser.add_argument("--ccr", default="0.5")
    parser.add_argument("--t-end", type=float, default=4.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--nx", type=int, default=2, help="grain cells along the flow")
    a = parser.parse_args()
    grid = [(a.resolution, float(v), float(c), a.t_end, a.nx)
            for c in a.ccr.split(",") for v in a.vcr.split(",")]
    with ProcessPoolExecutor(a.workers) as pool:
        rows = list(pool.map(point, grid))
    print(f"S/dx = {a.resolution:g}, {a.nx} cells, t_end = {a.t_end:g} S/U (steady mode)")
    print("| V_cr/U at S/dx=60 | V_cr/U run | C_cr/C_in | K_fin/K_init (15) | tau U/S | "
          "K/K_init at end | first onset t U/S | deposits | max density var. | max tracking err. "
          "| wall s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        if "K_fin" not in r:
            print(f"| {r['vcr60']:g} | {r['vcr']:.3g} | {r['ccr']:g} | - | - | - | - | - | - | - | "
                  f"{r['wall']:.0f} ({r.get('error', '')}) |")
            continue
        print(f"| {r['vcr60']:g} | {r['vcr']:.3g} | {r['ccr']:g} | {r['K_fin']:.3f} | "
              f"{r['tau_star']:.2f} | {r['K_end']:.3f} | "
              f"{'-' if r['onset_star'] is None else format(r['onset_star'], '.2f')} | "
              f"{r['deposits']} | {r['density']:.3f} | "
              f"{r['tracking']:.3f} | {r['wall']:.0f} |")
    for c in sorted({r["ccr"] for r in rows}):
        fins = [r["K_fin"] for r in rows if "K_fin" in r and r["ccr"] == c]
        if len(fins) > 1:
            print(f"C_cr/C_in {c:g}: K_fin monotone in V_cr/U:", bool(np.all(np.diff(fins) <= 0.02)))


if __name__ == "__main__":
    main()
