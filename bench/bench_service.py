"""Service speed figures on this machine, against a real uvicorn server and worker.

    python bench/bench_service.py            # SQLite + filesystem broker in a temp dir
    DATABASE_URL=postgresql+psycopg://postgres@127.0.0.1:5432/test \
    BROKER_URL=redis://127.0.0.1:6379/0 python bench/bench_service.py

Prints: upload-and-derive time of a 100,000-row log (request round trip) as CSV and as an
.xlsx workbook, read-back time of its permeability series as JSON, and queue latency (job
created -> job running, from the database's own timestamps) with an idle worker. Targets:
1.5 s (CSV), 3 s (.xlsx), 0.3 s, 0.5 s median.
"""

from __future__ import annotations

import json
import statistics
import time
from datetime import datetime

import httpx
import orjson
from live_service import live_service

from tests.spreadsheets import xlsx_bytes
from tests.synthetic import metadata_for, slim_tube_log


def as_xlsx(raw: bytes) -> bytes:
    """The synthetic CSV log as a workbook: header row, then numbers as number cells."""
    lines = raw.decode().splitlines()
    rows: list[list[object]] = [[lines[0]], lines[1].split(",")]
    rows += [[float(c) for c in line.split(",")] for line in lines[2:]]
    return xlsx_bytes({"Log": rows})


def main() -> None:
    with live_service("bench") as service:
        run(service.base, service.env, service.token)


def run(base: str, env: dict, token: str) -> None:
    print(f"database: {env.get('DATABASE_URL', 'SQLite (embedded)').split('@')[-1]}; "
          f"broker: {env.get('BROKER_URL', 'filesystem (embedded)')}")
    client = httpx.Client(timeout=60, headers={"Authorization": f"Bearer {token}"})
    upload_times, ids = [], []
    for seed in range(5):
        raw, truth = slim_tube_log(n_points=100_000, step_min=0.1, noise=0.002, seed=seed)
        meta = json.dumps(metadata_for(truth, f"bench {seed}"))
        t0 = time.perf_counter()
        r = client.post(f"{base}/experiments", files={"file": ("big.csv", raw, "text/csv")},
                        data={"metadata": meta})
        upload_times.append(time.perf_counter() - t0)
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
    print(f"upload + derive, 100,000 rows ({len(raw) / 1e6:.1f} MB): "
          f"median {statistics.median(upload_times):.3f} s, max {max(upload_times):.3f} s "
          f"(target < 1.5 s)")

    xlsx_times = []
    for seed in range(5):
        raw, truth = slim_tube_log(n_points=100_000, step_min=0.1, noise=0.002, seed=10 + seed)
        book = as_xlsx(raw)
        meta = json.dumps(metadata_for(truth, f"bench xlsx {seed}"))
        t0 = time.perf_counter()
        r = client.post(f"{base}/experiments", files={"file": ("big.xlsx", book)},
                        data={"metadata": meta})
        xlsx_times.append(time.perf_counter() - t0)
        assert r.status_code == 201, r.text
        assert r.json()["n_points"] == 100_000 and r.json()["parse"]["format"] == "xlsx"
    print(f"upload + derive, 100,000 rows as .xlsx ({len(book) / 1e6:.1f} MB): "
          f"median {statistics.median(xlsx_times):.3f} s, max {max(xlsx_times):.3f} s "
          f"(target < 3 s)")

    for columns in (None, "all"):
        fetch_times, parse_times = [], []
        for _ in range(10):
            t0 = time.perf_counter()
            r = client.get(f"{base}/experiments/{ids[0]}/permeability",
                           params={"columns": columns} if columns else None)
            t1 = time.perf_counter()
            body = orjson.loads(r.content)
            fetch_times.append(t1 - t0)
            parse_times.append(time.perf_counter() - t1)
        assert body["n_points"] == 100_000
        print(f"read back 100,000-point series as JSON, {len(body['columns'])} columns "
              f"({len(r.content) / 1e6:.1f} MB): request median "
              f"{statistics.median(fetch_times):.3f} s, max {max(fetch_times):.3f} s "
              f"(target < 0.3 s); client-side orjson parse median "
              f"{statistics.median(parse_times):.3f} s")

    small_raw, small_truth = slim_tube_log(n_points=50)
    small = client.post(f"{base}/experiments", files={"file": ("s.csv", small_raw, "text/csv")},
                        data={"metadata": json.dumps(metadata_for(small_truth))}).json()
    latencies = []
    for _ in range(15):
        job = client.post(f"{base}/experiments/{small['id']}/fits",
                          json={"model": "slim_tube"}).json()["job"]
        while job["status"] in ("queued", "running"):
            time.sleep(0.05)
            job = client.get(f"{base}/jobs/{job['id']}").json()
        started = datetime.fromisoformat(job["started_at"])
        created = datetime.fromisoformat(job["created_at"])
        latencies.append((started - created).total_seconds())
    print(f"queue latency (created -> running, idle worker, {len(latencies)} jobs): median "
          f"{statistics.median(latencies):.3f} s, max {max(latencies):.3f} s (target < 0.5 s)")


if __name__ == "__main__":
    main()
