"""Cross-rate validation on the digitized rate series: calibrate on one rate, predict the others.

    PYTHONPATH=. python validation/cross_rate.py [--values 0.25,0.75,1.5,2.25,3.0,3.75]
        [--resolution 20] [--nx 2] [--t-end 3] [--workers 2] [--chart chart.json]

Series (``worker/models/data/literature``): Jafari Behbahani et al. 2013, 22.8 mD at 1, 3, 10
and 30 cm3/h; Ali and Islam 1998, 11.3 mD at 30, 120 and 180 cm3/h. x is pore volumes
injected, absolute errors (digitized figures).

(a) Pore-scale route, as the service's calibration does it (``worker.models.calibration``):
(21) fitted to the calibration rate (T fixed at 1 PV or free, by AIC); V_cr/U from the
inverse of the design chart (the paper_figure7 groups at ``--resolution``, ``--nx`` cells,
over ``--values`` of V_cr/U; one pore-scale run per value, made once and shared by every
series); tau mapped through the length scale S_eff. At another rate q2 the groups are the
same with V_cr/U scaled by q1/q2, so K_fin/K_init and tau U/S are read off the same chart at
V_cr/U q1/q2 (between the runs: linear; below the smallest value: towards K_fin = 1 at
V_cr/U = 0, where nothing deposits). In pore volumes the mapping is rate-free:
``tau_PV = tau_star S_eff / (phi L)``, so ``tau_PV2 = tau_PV1 tau_star(V2) / tau_star(V1)``;
T (in PV) is the calibration's. The service runs a pore-scale simulation per prediction;
here the chart's interpolation stands in for it (its error at this resolution is what the
suite's recovery test bounds: within 0.05 of K_fin/K_init).

(b) Macro models fitted jointly with all parameters shared, leaving the predicted rate out
(``worker.models.fit_joint``): the slim-tube model (21) with T free, and Civan's power law.

Prints the markdown tables of docs/calibration.md.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from worker.models import fit_joint, get_model
from worker.models.calibration import CalibrationError, fit_target, invert_1d, rmse
from worker.models.literature import load_runs
from worker.models.slim_tube import slim_tube

SERIES = {"Jafari Behbahani 2013, 22.8 mD": ("behbahani-2013", 22.8),
          "Ali and Islam 1998, 11.3 mD": ("ali-1998", 11.3)}
MACRO = {"slim_tube (T free)": ("slim_tube", ["k_fin_ratio", "tau", "T"]),
         "civan_power_law": ("civan_power_law", ["theta_inf", "t_dep"])}


def chart_point(args: tuple[float, float, int, float]) -> dict:
    """One pore-scale run of the design chart: K_fin/K_init and tau U/S from (15)."""
    from worker.sph import run
    from worker.sph.postprocess import fit_single_cell
    from worker.sph.presets import PAPER_FIGURE7
    from worker.sph.similarity import SimilaritySpec

    value, resolution, nx, t_end = args
    spec = SimilaritySpec.from_dict({**PAPER_FIGURE7.to_dict(), "S_over_dx": resolution,
                                     "nx": nx, "t_end": t_end, "V_cr_over_U": value,
                                     "snapshot_times": [], "series_every": 50, "threads": 1})
    from worker.sph.simulation import RunUnstable

    t0 = time.perf_counter()
    try:
        res = run(spec.to_config())
    except RunUnstable as exc:
        return {"V_cr_over_U": value, "error": str(exc)[:160], "wall_s": time.perf_counter() - t0}
    fit = fit_single_cell(res.series["t"], res.series["K_ratio"])
    p = {q["name"]: q["value"] for q in fit["parameters"]}
    return {"V_cr_over_U": value, "k_fin_ratio": p["k_fin_ratio"],
            "tau_star": p["tau"] / spec.time_scale, "wall_s": time.perf_counter() - t0}


def read_chart(chart: list[dict], value: float) -> tuple[float, float]:
    """K_fin/K_init and tau U/S at ``value`` (linear; towards (0, K = 1) below the chart)."""
    v = np.array([c["V_cr_over_U"] for c in chart])
    k = np.array([c["k_fin_ratio"] for c in chart])
    ts = np.array([c["tau_star"] for c in chart])
    if value < v[0]:
        w = value / v[0]
        return float(1.0 + w * (k[0] - 1.0)), float(ts[0])
    return float(np.interp(value, v, k)), float(np.interp(value, v, ts))


def series_runs(key: str, perm: float) -> list:
    runs = [r for r in load_runs() if r.run_id.startswith(key) and r.permeability_md == perm]
    return sorted(runs, key=lambda r: r.rate_cm3_h)


def pore_scale_route(runs: list, chart: list[dict]) -> list[dict]:
    rows = []
    for cal in runs:
        try:
            target = fit_target(cal.pvi, cal.k_ratio, 1.0, x_unit="PV", error_model="absolute")
        except CalibrationError as exc:
            rows.append({"calibrated_on": cal.rate_cm3_h, "error": str(exc)})
            continue
        try:
            inv = invert_1d([c["V_cr_over_U"] for c in chart], [c["k_fin_ratio"] for c in chart],
                            [c["tau_star"] for c in chart], target["k_fin_ratio"])
        except CalibrationError as exc:
            rows.append({"calibrated_on": cal.rate_cm3_h, "target": target,
                         "error": str(exc).split(";")[0]})
            continue
        v1, ts1 = inv["value"], inv["tau_star"]["value"]
        tau_pv_per_star = target["tau"]["value"] / ts1
        T = target["T"]["value"]
        preds = {}
        for other in runs:
            v2 = v1 * cal.rate_cm3_h / other.rate_cm3_h
            k2, ts2 = read_chart(chart, v2)
            curve = slim_tube(other.pvi, k2, ts2 * tau_pv_per_star, T, target["alpha"])
            preds[other.rate_cm3_h] = {"V_cr_over_U": v2, "k_fin_ratio": k2,
                                       "tau_pv": ts2 * tau_pv_per_star,
                                       "rmse": rmse(curve, other.k_ratio),
                                       "measured_min": float(other.k_ratio.min())}
        rows.append({"calibrated_on": cal.rate_cm3_h, "target": target, "V_cr_over_U": v1,
                     "ci": [inv["ci95_low"], inv["ci95_high"]], "predictions": preds})
    return rows


def macro_route(runs: list) -> dict[str, dict[float, float | str]]:
    out: dict[str, dict[float, float | str]] = {}
    for label, (model, shared) in MACRO.items():
        out[label] = {}
        for held in runs:
            train = [r for r in runs if r is not held]
            datasets = [{"x": r.pvi, "y": r.k_ratio, "label": f"{r.rate_cm3_h:g}"} for r in train]
            try:
                fit = fit_joint(model, datasets, shared, x_unit="PV", error_model="absolute")
                # every free parameter is shared: the first dataset's are everyone's
                values = {p["name"]: p["value"]
                          for p in fit.to_dict()["datasets"][0]["parameters"]}
                curve = get_model(model).function(held.pvi, **values)
                out[label][held.rate_cm3_h] = rmse(curve, held.k_ratio)
            except Exception as exc:  # noqa: BLE001 - a table cell says why
                out[label][held.rate_cm3_h] = f"failed: {exc}"[:60]
    return out


def _f(v, d=3):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{d}g}"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--values", default="0.25,0.75,1.5,2.25,3.0,3.75")
    parser.add_argument("--resolution", type=float, default=20.0)
    parser.add_argument("--nx", type=int, default=2)
    parser.add_argument("--t-end", type=float, default=3.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--chart", default="", help="read/write the chart's runs here (JSON)")
    a = parser.parse_args()
    path = Path(a.chart) if a.chart else None
    if path and path.exists():
        chart = json.loads(path.read_text())
    else:
        grid = [(float(v), a.resolution, a.nx, a.t_end) for v in a.values.split(",")]
        with ProcessPoolExecutor(a.workers) as pool:
            chart = list(pool.map(chart_point, grid))
        if path:
            path.write_text(json.dumps(chart, indent=1))
    chart.sort(key=lambda c: c["V_cr_over_U"])
    print(f"Chart: S/dx = {a.resolution:g}, {a.nx} cells, t_end {a.t_end:g} S/U")
    print("| V_cr/U | K_fin/K_init | tau U/S | wall s |\n| --- | --- | --- | --- |")
    for c in [c for c in chart if "error" in c]:
        print(f"| {c['V_cr_over_U']:g} | - | - | {c['wall_s']:.0f} ({c['error']}) |")
    chart = [c for c in chart if "error" not in c]
    for c in chart:
        print(f"| {c['V_cr_over_U']:g} | {c['k_fin_ratio']:.3f} | {c['tau_star']:.2f} | "
              f"{c.get('wall_s', 0):.0f} |")
    for title, (key, perm) in SERIES.items():
        runs = series_runs(key, perm)
        rates = [r.rate_cm3_h for r in runs]
        print(f"\n### {title}\n")
        print("(a) pore-scale route: RMSE of K/K0 per predicted rate (the calibration rate's "
              "own column is the fit of the calibrated point)\n")
        print("| calibrated on (cm3/h) | target K_fin/K_init (21) | T variant | V_cr/U | "
              + " | ".join(f"{q:g} cm3/h" for q in rates) + " |")
        print("| --- | --- | --- | --- | " + " | ".join("---" for _ in rates) + " |")
        for row in pore_scale_route(runs, chart):
            if "error" in row:
                t = row.get("target")
                k = _f(t["k_fin_ratio"]["value"]) if t else "-"
                print(f"| {row['calibrated_on']:g} | {k} | {t['variant'] if t else '-'} | "
                      f"not calibrated: {row['error']} | " + " | ".join("-" for _ in rates) + " |")
                continue
            cells = []
            for q in rates:
                p = row["predictions"][q]
                cells.append(f"{p['rmse']:.3f} (K_fin {p['k_fin_ratio']:.2f})")
            print(f"| {row['calibrated_on']:g} | {row['target']['k_fin_ratio']['value']:.3f} | "
                  f"{row['target']['variant']} | {row['V_cr_over_U']:.3g} | " + " | ".join(cells)
                  + " |")
        print("\n(b) macro models, all parameters shared, fitted to the other rates: RMSE of "
              "K/K0 at the left-out rate\n")
        print("| model | " + " | ".join(f"{q:g} cm3/h" for q in rates) + " |")
        print("| --- | " + " | ".join("---" for _ in rates) + " |")
        for label, cells in macro_route(runs).items():
            print(f"| {label} | " + " | ".join(
                c if isinstance(c, str) else f"{c:.3f}" for c in cells.values()) + " |")


if __name__ == "__main__":
    main()
