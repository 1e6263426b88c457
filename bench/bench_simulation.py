"""Pore-scale runs as jobs: overhead beyond the solver, and the cost of a progress read.

    python bench/bench_simulation.py           # SQLite + filesystem broker
    DATABASE_URL=postgresql+psycopg://postgres@127.0.0.1:5432/test \
    BROKER_URL=redis://127.0.0.1:6379/0 python bench/bench_simulation.py

Job overhead: for small runs (~450 particles) submitted one after the other to an idle
worker, (finished_at - POST sent) minus the solver's own wall time (the time loop, from the
run's summary), i.e. submit + queue + start + set-up + storing results. Progress reads:
``GET /simulations/{id}`` round trips while a run is running. Targets: overhead < 1 s,
progress read < 20 ms.
"""

from __future__ import annotations

import statistics
import time
from datetime import datetime

import httpx
from live_service import live_service

SMALL = {"geometry": "array", "nx": 1, "ny": 1, "dx": 1e-5, "spinup_time": 2e-4}


def wait(client: httpx.Client, url: str, final: bool = True, poll_s: float = 0.01) -> dict:
    while True:
        sim = client.get(url).json()
        if (sim["status"] in ("succeeded", "failed", "cancelled")) == final or \
                (not final and sim["status"] == "running" and sim["steps_done"] > 0):
            return sim
        time.sleep(poll_s)


def main() -> None:
    with live_service("benchsim") as service:
        print(service.describe())
        root = service.base.removesuffix("/api/v1")
        client = httpx.Client(base_url=root, timeout=60,
                              headers={"Authorization": f"Bearer {service.token}"})
        base = "/api/v1"
        # The first run in a fresh worker loads the numba kernels; reported separately.
        rows = []
        for k in range(6):
            sent = datetime.now().astimezone()
            r = client.post(f"{base}/simulations", json={
                "parameters": {**SMALL, "t_end": 2e-3 + 1e-5 * k}})
            assert r.status_code == 202, r.text
            sim = wait(client, r.json()["simulation_url"])
            assert sim["status"] == "succeeded", sim["error"]
            created = datetime.fromisoformat(sim["created_at"])
            started = datetime.fromisoformat(sim["started_at"])
            finished = datetime.fromisoformat(sim["finished_at"])
            solver = sim["summary"]["wall_time_s"]
            rows.append({"total": (finished - sent).total_seconds(), "solver": solver,
                         "queue": (started - created).total_seconds(),
                         "overhead": (finished - sent).total_seconds() - solver})
        first, rest = rows[0], rows[1:]
        print(f"first run in a fresh worker: total {first['total']:.3f} s, solver "
              f"{first['solver']:.3f} s, overhead {first['overhead']:.3f} s")
        med = {k: statistics.median(r[k] for r in rest) for k in rest[0]}
        print(f"job overhead, {len(rest)} small runs ({sim['n_particles']} particles, "
              f"{sim['n_steps']} steps): median {med['overhead']:.3f} s, max "
              f"{max(r['overhead'] for r in rest):.3f} s (queue {med['queue'] * 1e3:.1f} ms, "
              f"solver {med['solver']:.3f} s, total {med['total']:.3f} s)  [target < 1 s]")

        r = client.post(f"{base}/simulations", json={"parameters": {**SMALL, "t_end": 0.3}})
        url = r.json()["simulation_url"]
        wait(client, url, final=False)
        times = []
        for _ in range(300):
            t0 = time.perf_counter()
            sim = client.get(url).json()
            times.append((time.perf_counter() - t0) * 1e3)
        client.post(f"{url}/cancel")
        times.sort()
        print(f"progress read while running ({len(times)} reads, status {sim['status']}, "
              f"progress {sim['progress']:.0%}): median {statistics.median(times):.1f} ms, "
              f"p95 {times[int(0.95 * len(times))]:.1f} ms, p99 {times[int(0.99 * len(times))]:.1f} "
              "ms  [target < 20 ms]")


if __name__ == "__main__":
    main()
