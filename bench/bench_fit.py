"""Time one slim-tube fit (k_fin_ratio, tau, T free) to 10,000 noisy points.

Run: ``PYTHONPATH=. python bench/bench_fit.py``. Target: median under 0.2 s.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from worker.models import fit_model, slim_tube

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


if __name__ == "__main__":
    main()
