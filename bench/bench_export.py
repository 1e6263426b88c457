"""Series export of a 2-million-point log: time, API memory, and health latency meanwhile.

    python bench/bench_export.py [--points 2000000]
    DATABASE_URL=postgresql+psycopg://postgres@127.0.0.1:5432/test \\
        BROKER_URL=redis://127.0.0.1:6379/0 python bench/bench_export.py

A small log is uploaded to a live service (uvicorn process, own database), then its stored
arrays are replaced by ``--points``-long ones. Prints, for ``GET .../permeability?format=csv
&columns=all`` and for the JSON form: wall time, bytes, and the API process's peak resident
memory above its level before the download (curl downloads) (``/proc/<pid>/status`` VmHWM after resetting it
through ``clear_refs``); then the same with two CSV downloads at once while ``/health`` is
polled every 20 ms (p50/p99/max). Targets (issue 15): CSV under 5 s, under 200 MB extra,
health p99 under 100 ms while two run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import threading
import time
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench.live_service import live_service  # noqa: E402
from tests.synthetic import metadata_for, slim_tube_log  # noqa: E402


def _grow(env: dict[str, str], experiment_id: int, n: int) -> None:
    """Replace the experiment's stored arrays by ``n``-point ones (as a long log would give)."""
    from sqlalchemy import create_engine, update
    from sqlalchemy.orm import Session

    from backend.db.tables import Experiment, SeriesArray
    from backend.settings import Settings

    rng = np.random.default_rng(0)
    t = np.arange(n, dtype=np.float64) * 2.0
    arrays = {"time_s": t, "source_line": np.arange(3, n + 3, dtype=np.int64),
              "p_in_pa": 7e6 + rng.normal(0, 1e3, n), "p_out_pa": np.full(n, 6.9e6),
              "dp_pa": 1e5 + rng.normal(0, 1e3, n), "rate_m3_s": np.full(n, 1.6667e-8),
              "k_m2": 4.9e-12 * np.exp(-t / t[-1]), "k_over_k0": np.exp(-t / t[-1]),
              "pvi": t / 8950.0, "flags": np.zeros(n, dtype=np.int64)}
    url = Settings(database_url=env.get("DATABASE_URL"), data_dir=env["DATA_DIR"]).sqlalchemy_url
    engine = create_engine(url)
    with Session(engine) as session:
        for name, values in arrays.items():
            session.execute(update(SeriesArray).where(
                SeriesArray.experiment_id == experiment_id, SeriesArray.name == name).values(
                dtype=values.dtype.newbyteorder("<").str, length=n,
                data=values.astype(values.dtype.newbyteorder("<")).tobytes()))
        session.execute(update(Experiment).where(Experiment.id == experiment_id).values(n_points=n))
        session.commit()
    engine.dispose()


def _api_pid(port: int) -> int:
    """The uvicorn process listening on ``port`` (the one ApiServer started)."""
    import subprocess

    out = subprocess.run(["ss", "-ltnpH", f"sport = :{port}"], capture_output=True, text=True).stdout
    return int(out.split("pid=")[1].split(",")[0])


def _memory_kb(pid: int, key: str) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


def _reset_peak(pid: int) -> int:
    Path(f"/proc/{pid}/clear_refs").write_text("5")
    return _memory_kb(pid, "VmRSS")


def _download(base: str, token: str, url: str, out: dict) -> None:
    """Download with curl (C): the client costs the shared CPUs as little as possible."""
    import subprocess

    done = subprocess.run(
        ["curl", "-sS", "--fail", "-o", "/dev/null", "-H", f"Authorization: Bearer {token}",
         "-w", "%{time_total} %{size_download}", base + url],
        capture_output=True, text=True, check=True)
    seconds, size = done.stdout.split()
    out["s"], out["bytes"] = float(seconds), int(size)


def _timed_get(client: httpx.Client, path: str) -> float:
    start = time.perf_counter()
    client.get(path).raise_for_status()
    return (time.perf_counter() - start) * 1000


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--points", type=int, default=2_000_000)
    args = parser.parse_args()
    with live_service("export", workers=0) as service:
        headers = {"Authorization": f"Bearer {service.token}"}
        raw, truth = slim_tube_log(n_points=50)
        with httpx.Client(base_url=service.base, headers=headers, timeout=60) as client:
            experiment = client.post("/experiments", files={"file": ("l.csv", raw)},
                                     data={"metadata": json.dumps(metadata_for(truth))}).json()
            _grow(service.env, experiment["id"], args.points)
            port = int(service.base.split(":")[2].split("/")[0])
            pid = _api_pid(port)
            url = f"/experiments/{experiment['id']}/permeability"
            print(f"{args.points} points, {service.describe()}")
            for label, query in (("CSV, all columns", "?format=csv&columns=all"),
                                 ("JSON, all columns", "?columns=all")):
                before = _reset_peak(pid)
                result: dict = {}
                _download(service.base, service.token, url + query, result)
                extra = (_memory_kb(pid, "VmHWM") - before) / 1024
                print(f"  {label}: {result['s']:.2f} s, {result['bytes'] / 1e6:.0f} MB, "
                      f"peak API memory +{extra:.0f} MB")
            with httpx.Client(base_url=service.base) as poller:
                idle = sorted(_timed_get(poller, "/health") for _ in range(100))
            print(f"  /health alone: p50 {statistics.median(idle):.1f} ms, p99 {idle[98]:.1f} ms")
            before = _reset_peak(pid)
            results = [{}, {}]
            threads = [threading.Thread(target=_download, args=(
                service.base, service.token, url + "?format=csv&columns=all", r))
                for r in results]
            latencies = []
            for thread in threads:
                thread.start()
            with httpx.Client(base_url=service.base) as poller:
                while any(t.is_alive() for t in threads):
                    latencies.append(_timed_get(poller, "/health"))
                    time.sleep(0.02)
            for thread in threads:
                thread.join()
            extra = (_memory_kb(pid, "VmHWM") - before) / 1024
            latencies.sort()
            p99 = latencies[min(len(latencies) - 1, int(0.99 * len(latencies)))]
            print(f"  two CSV downloads at once: {max(r['s'] for r in results):.2f} s, peak API "
                  f"memory +{extra:.0f} MB; /health during them: {len(latencies)} requests, "
                  f"p50 {statistics.median(latencies):.1f} ms, p99 {p99:.1f} ms, "
                  f"max {latencies[-1]:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
