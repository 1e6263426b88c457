"""The cost of a six-point calibration at a coarse resolution, with two workers.

    DATABASE_URL=postgresql+psycopg://postgres@127.0.0.1:5432/test \
    BROKER_URL=redis://127.0.0.1:6379/0 NUMBA_NUM_THREADS=1 python bench/bench_calibration.py \
        [--resolution 20] [--nx 2] [--t-end 3] [--workers 2]

A synthetic curve made with (21) (K_fin/K_init 0.40, tau 3000 s, the paper's tube at
60 cm3/h) is uploaded to a live service (its own database and queue, uvicorn, ``--workers``
Celery workers); a calibration over six values of V_cr/U (1.5 to 3.0) is started, and its
progress polled until it has finished. Reported: the wall time of the whole calibration
(target: under 30 minutes) and where it goes: the submission (target fit, costing, queueing),
each sweep run (queue wait and solver time, from the job rows), the wait for the sweep's
last run, the inversion and the confirming run. Then the same calibration again: every run
is reused, and it finishes at submission.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from datetime import datetime
from pathlib import Path

import httpx
from live_service import live_service

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from tests.synthetic import metadata_for, slim_tube_log  # noqa: E402

VALUES = [1.5, 1.8, 2.1, 2.4, 2.7, 3.0]


def _t(stamp: str | None) -> float | None:
    return datetime.fromisoformat(stamp).timestamp() if stamp else None


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--resolution", type=float, default=20.0)
    parser.add_argument("--nx", type=int, default=2)
    parser.add_argument("--t-end", type=float, default=3.0)
    parser.add_argument("--workers", type=int, default=2)
    a = parser.parse_args()
    base = {"S_over_dx": a.resolution, "nx": a.nx, "t_end": a.t_end}
    # The shared machine runs other work at normal priority; the runs' time limits (set
    # from the measured throughput) would cut them off there.
    with live_service("benchcal", workers=a.workers,
                      extra_env={"SPH_TIME_LIMIT_MIN_S": "7200"}) as service:
        print(service.describe(), f"; {a.workers} workers; load average at start "
              f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
        client = httpx.Client(base_url=service.base, timeout=120,
                              headers={"Authorization": f"Bearer {service.token}"})
        raw, truth = slim_tube_log(n_points=300, k_fin_ratio=0.40, tau_s=3000.0, noise=0.005,
                                   seed=11)
        exp = client.post("/experiments", files={"file": ("l.csv", raw, "text/csv")},
                          data={"metadata": json.dumps(metadata_for(truth))}).json()
        body = {"experiment_id": exp["id"], "vary": {"V_cr_over_U": {"values": VALUES}},
                "base_groups": base}
        t0 = time.time()
        accepted = client.post("/calibrations", json=body)
        t_submitted = time.time()
        assert accepted.status_code == 202, accepted.text
        url = accepted.json()["calibration_url"].removeprefix("/api/v1")
        t_sweep_done = None
        while True:
            cal = client.get(url).json()
            if t_sweep_done is None and cal["status"] != "sweeping":
                t_sweep_done = time.time()
            if cal["status"] in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(1.0)
        t_end = time.time()
        print(f"status {cal['status']} {cal['error'] or ''}")
        print(f"whole calibration: {t_end - t0:.0f} s ({(t_end - t0) / 60:.1f} min)")
        print(f"  submission (target fit, 6 points costed, runs queued): {t_submitted - t0:.2f} s")
        sims = []
        for p in cal["points"]:
            sims.append(client.get(f"/simulations/{p['simulation_id']}").json())
        for s in sims:
            if not (s["started_at"] and s["finished_at"]):
                print(f"  run #{s['id']}: {s['status']}, not run to its end")
                continue
            queued = _t(s["started_at"]) - _t(s["created_at"])
            ran = _t(s["finished_at"]) - _t(s["started_at"])
            print(f"  run #{s['id']} V_cr/U = {s['groups']['V_cr_over_U']:g}: waited "
                  f"{queued:.0f} s, ran {ran:.0f} s ({s['n_particles']} particles, "
                  f"{s['steps_done']} steps, {s['particle_steps_per_s']:.3g} particle-steps/s)")
        ended = [s for s in sims if s["started_at"] and s["finished_at"]]
        if not ended:
            return
        last = max(_t(s["finished_at"]) for s in ended)
        print(f"  sweep: {last - t0:.0f} s from submission to its last run's end; "
              f"solver time summed {sum(_t(s['finished_at']) - _t(s['started_at']) for s in ended):.0f} s")
        for r in (cal["result"] or {}).get("refinements", []):
            c = client.get(f"/simulations/{r['simulation_id']}").json()
            print(f"  earlier confirming run #{c['id']} V_cr/U = {r['V_cr_over_U']:.3f}: "
                  f"K_fin/K_init {r['k_fin_ratio']:.3f} (off by {r['k_fin_error']:+.3f}), ran "
                  f"{_t(c['finished_at']) - _t(c['started_at']):.0f} s")
        if cal["confirm_simulation_id"]:
            c = client.get(f"/simulations/{cal['confirm_simulation_id']}").json()
            print(f"  inversion and confirming run queued {(_t(c['created_at']) - last):.2f} s "
                  f"after the sweep's last run; confirming run waited "
                  f"{_t(c['started_at']) - _t(c['created_at']):.0f} s, ran "
                  f"{_t(c['finished_at']) - _t(c['started_at']):.0f} s; prediction stored "
                  f"{t_end - _t(c['finished_at']):.1f} s after it (within one poll)")
        if cal["status"] == "succeeded":
            r = cal["result"]
            v = r["calibrated"]["V_cr_over_U"]
            print(f"  target K_fin/K_init {cal['target']['k_fin_ratio']['value']:.3f}; "
                  f"V_cr/U = {v['value']:.3f} [{v['ci95_low']:.3f}, {v['ci95_high']:.3f}]; "
                  f"confirming run {r['confirmation']['k_fin_ratio']['value']:.3f}; "
                  f"prediction RMSE {cal['prediction']['rmse']:.4f}")
        print(f"load average at the end {os.getloadavg()[0]:.1f} (1 min), "
              f"{os.getloadavg()[2]:.1f} (15 min)")
        t1 = time.time()
        again = client.post("/calibrations", json=body).json()
        print(f"the same calibration again: {again['reused_runs']} of 6 runs reused, status "
              f"{again['calibration']['status']} after {time.time() - t1:.2f} s")


if __name__ == "__main__":
    main()
