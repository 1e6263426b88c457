"""The paper's Figure 7 run (preset ``paper_figure7``) and its figures for docs/sph-figure7.md.

    PYTHONPATH=. python validation/paper_figure7.py [OUT] [--threads N] [--resolution S_OVER_DX]
        [--set GROUP=VALUE ...]

Runs ``examples/sph/paper_figure7.toml`` (the preset; S/dx = 60, four grains, constant
rate, deposition and re-entrainment, steady mode) with two threads, then prints: the wall
time, K/K_init and the deposit count per cell at tenths of the run, the three regions
(onset: K first 2 % below K_init; the last quarter's variation of K/K_init and of the
deposit count), the fit of (15) with tau in s and in S/U, the per-cell onset times and their
mean delay, the peak Mach number and density variation, the tracking error of the drive,
and where steady mode stopped the run. Writes the run folder to OUT
(default ``var/figure7``) and the snapshots for Figures 5 and 6.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from worker.sph import run
from worker.sph.postprocess import fit_single_cell
from worker.sph.presets import PAPER_FIGURE7
from worker.sph.similarity import SimilaritySpec


def last_quarter_variation(values: np.ndarray, t: np.ndarray) -> float:
    """(max - min) / mean over the last quarter of the injection time."""
    keep = t >= 0.75 * t.max()
    v = values[keep]
    return float((v.max() - v.min()) / abs(v.mean())) if v.size and v.mean() else float("nan")


def regions(series: dict[str, np.ndarray]) -> dict[str, float | None]:
    t, k = series["t_dimensionless"], series["K_ratio"]
    after = t >= 0
    below = np.flatnonzero(after & (k < 0.98))
    return {
        "onset_t_star": float(t[below[0]]) if below.size else None,
        "last_quarter_K_variation": last_quarter_variation(k[after], t[after]),
        "last_quarter_deposit_variation": last_quarter_variation(series["deposits"][after], t[after]),
        "K_ratio_final": float(k[-1]),
    }


def throat_openings(snapshot: Path, D: float, S: float, dx: float) -> list[float]:
    """Open fraction of each cell's throat: the widest gap left by deposits, over ``S - D``.

    The throat of cell ``k`` is the segment ``x = (k + 1/2) S`` from the grain's top to the
    next grain's bottom across the periodic boundary; a deposit particle within ``dx`` of
    that line blocks ``dx`` of it around its own height (Figures 5 and 6: the layers that
    narrow the throats).
    """
    z = np.load(snapshot)
    w0 = S - D
    deposits = z["kind"] == 2
    x, y = z["x"][deposits], z["y"][deposits]
    n_cells = int(round(float(z["Lx"]) / S))
    out = []
    for k in range(n_cells):
        near = np.abs(x - (k + 0.5) * S) < dx
        across = np.sort(np.mod(y[near] - 0.5 * (S + D), S))
        across = across[across < w0 + 0.5 * dx]
        starts = np.concatenate([across - 0.5 * dx, [w0]])   # free space ends here
        ends = np.concatenate([[0.0], across + 0.5 * dx])     # and starts again here
        gaps = starts - ends
        out.append(float(max(gaps.max(), 0.0) / w0))
    return out


def progress_printer(t0: float, every_s: float = 60.0):
    """An ``on_chunk`` hook printing t U/S, K/K_init and the deposit count about every minute."""
    last = [t0]

    def hook(recorder) -> bool:
        now = time.perf_counter()
        if recorder.rows and now - last[0] >= every_s:
            last[0] = now
            row = dict(zip(recorder.columns, recorder.rows[-1]))
            print(f"  [{now - t0:6.0f} s] t U/S {row['t_dimensionless']:6.3f}  "
                  f"K/K_init {row['K_ratio']:.4f}  deposits {int(row['deposits'])}", flush=True)
        return False

    return hook


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out", nargs="?", type=Path, default=Path("var/figure7"))
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--resolution", type=float, default=None,
                        help="S/dx instead of the preset's 60 (a quicker look)")
    parser.add_argument("--courant", type=float, default=None,
                        help="Courant number instead of the one runs by groups use")
    parser.add_argument("--checkpoint-every", type=int, default=20000,
                        help="steps between checkpoints in OUT (a failed run can be examined)")
    parser.add_argument("--set", action="append", default=[], metavar="GROUP=VALUE",
                        help="override one of the preset's groups (a number), e.g. capture_time=0.1")
    args = parser.parse_args()
    spec = PAPER_FIGURE7
    if args.resolution:
        spec = SimilaritySpec.from_dict({**spec.to_dict(), "S_over_dx": args.resolution})
    extra = {"threads": args.threads, "checkpoint_every": args.checkpoint_every}
    if args.courant:
        extra["Cr"] = args.courant
    for item in args.set:
        key, _, value = item.partition("=")
        extra[key.strip()] = float(value)
    spec = SimilaritySpec.from_dict({**spec.to_dict(), **extra})
    report = spec.report()
    print("chosen values:", json.dumps(report, indent=1))
    t0 = time.perf_counter()
    result = run(spec.to_config(), args.out, on_chunk=progress_printer(t0))
    wall = time.perf_counter() - t0
    s, summary = result.series, result.summary
    print(f"wall time {wall:.0f} s ({wall / 60:.1f} min), {summary['steps']} steps, "
          f"{summary['geometry']['n_total']} particles, "
          f"{summary['particle_steps_per_second']:.3g} particle-steps/s, {args.threads} threads")
    t_star = s["t_dimensionless"]
    rows = np.linspace(0, len(t_star) - 1, 11).astype(int)
    n_cells = len(summary["deposits_per_cell"])
    print("| t U/S | K/K_init | deposits | " + " | ".join(f"cell {k + 1}" for k in range(n_cells)) + " |")
    print("| --- " * (3 + n_cells) + "|")
    for q in rows:
        cells = " | ".join(str(int(s[f"deposits_cell_{k}"][q])) for k in range(n_cells))
        print(f"| {t_star[q]:.2f} | {s['K_ratio'][q]:.3f} | {int(s['deposits'][q])} | {cells} |")
    print("regions:", json.dumps(regions(s), indent=1))
    fit = fit_single_cell(s["t"], s["K_ratio"])
    values = {p["name"]: p for p in fit["parameters"]}
    ts = spec.time_scale
    print(f"fit (15): K_fin/K_init = {values['k_fin_ratio']['value']:.3f} "
          f"[{values['k_fin_ratio'].get('ci95_low')}, {values['k_fin_ratio'].get('ci95_high')}], "
          f"tau = {values['tau']['value']:.4g} s = {values['tau']['value'] / ts:.3f} S/U, "
          f"t_onset = {values['t_onset']['value'] / ts:.3f} S/U, RMSE {fit['rmse']:.4f}")
    onsets = summary["cell_onset_times"]
    print("cell onsets (S/U):", [None if v is None else round(v / ts, 3) for v in onsets],
          "mean delay:", None if summary["cell_onset_delay"] is None
          else round(summary["cell_onset_delay"] / ts, 3))
    print(f"max Mach {summary['max_mach']:.3f}, max density variation "
          f"{summary['max_density_error']:.4f}, drive {summary['drive']}")
    steady = summary["steady"]
    if steady is not None:
        print("steady mode:", "levelled off at t U/S = "
              f"{steady['t_stop'] / ts:.3f}" if steady["reached"] else "not levelled off by t_end",
              f"(K spread {steady['K_spread']:.4f}, deposit spread {steady['deposit_spread']})")
    print("warnings:", summary["warnings"])
    snaps = sorted((args.out / "snapshots").glob("snap_*.npz"))
    if snaps:
        cfg = spec.to_config()
        print("throat open fraction per cell (widest gap left by deposits / (S - D)):")
        for path in snaps:
            t_snap = float(np.load(path)["t_dimensionless"])
            fractions = throat_openings(path, cfg.D, cfg.S, cfg.dx)
            print(f"  t U/S {t_snap:5.2f}: " + "  ".join(f"{f:.2f}" for f in fractions))


if __name__ == "__main__":
    main()
