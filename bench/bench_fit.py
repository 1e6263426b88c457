"""Time one slim-tube fit (k_fin_ratio, tau, T free) to 10,000 noisy points, and a Wang-Civan
fit to one digitized run (Ali & Islam 1998, 120 cm3/h; alpha, beta, v_cr, gamma, t_onset free).

Run: ``PYTHONPATH=. python bench/bench_fit.py``. Targets: median under 0.2 s; Wang-Civan under
20 s on one core with its default profile-likelihood intervals (also timed with Wald ones; the
fitter is single-threaded; numba kernels are compiled and cached first).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from worker.models import fit_model, slim_tube
from worker.models.literature import load_runs

CSV = Path(__file__).resolve().parents[1].parent / "shared/data/literature/kk0_vs_pvi_digitized.csv"

N_POINTS = 10_000
REPEATS = 7
TRUTH = dict(k_fin_ratio=0.17, tau=5.0, T=100.0)


def main() -> None:
    x = np.linspace(0.0, 300.0, N_POINTS)
    y = slim_tube(x, **TRUTH) + np.random.default_rng(0).normal(0.0, 0.01, N_POINTS)
    fit_model("slim_tube", x, y)  # warm-up: imports, caches
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = fit_model("slim_tube", x, y)
        times.append(time.perf_counter() - start)
    values = ", ".join(f"{k}={result.values[k]:.4g}" for k in TRUTH)
    median_ms = statistics.median(times) * 1e3
    print(f"slim_tube fit, {N_POINTS} points, 3 free: median {median_ms:.1f} ms "
          f"(min {min(times) * 1e3:.1f}, max {max(times) * 1e3:.1f}, {REPEATS} runs); "
          f"nfev {result.nfev}; {values}")
    for loss in ("soft_l1",):
        start = time.perf_counter()
        fit_model("slim_tube", x, y, loss=loss)
        print(f"  one {loss} fit: {(time.perf_counter() - start) * 1e3:.1f} ms")
    bench_wang_civan()


def bench_wang_civan() -> None:
    (run,) = [r for r in load_runs(CSV)
              if r.first_author.startswith("M.A. Ali") and r.rate_cm3_h == 120]
    options = dict(x_unit="PV", conditions=run.conditions, free=["t_onset"])
    fit_model("wang_civan", run.pvi[:6], run.k_ratio[:6], x_unit="PV",
              conditions=run.conditions)  # compile / load the numba kernel
    for method in ("auto", "wald"):  # auto: profile-likelihood intervals (the default)
        times = []
        for _ in range(3):
            start = time.perf_counter()
            result = fit_model("wang_civan", run.pvi, run.k_ratio, interval_method=method,
                               **options)
            times.append(time.perf_counter() - start)
        print(f"wang_civan fit, {run.label} ({run.pvi.size} points, 5 free, intervals {method}): "
              f"median {statistics.median(times):.2f} s (min {min(times):.2f}, {len(times)} runs); "
              f"nfev {result.nfev}; AIC {result.aic:.1f}, rmse {result.rmse:.4f}")

if __name__ == "__main__":
    main()
