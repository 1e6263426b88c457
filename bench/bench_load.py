"""Read load: 50 concurrent clients for 60 s against two uvicorn workers on PostgreSQL.

    DATABASE_URL=postgresql+psycopg://postgres@127.0.0.1:5432/test \\
    BROKER_URL=redis://127.0.0.1:6379/0 python bench/bench_load.py [--clients 50] [--seconds 60]

Each client signs in with its own personal token and reads the experiment list, one
experiment, or one job's status, for ``--seconds`` after a ``--warmup`` (connections
opened, pools filled; not counted): every ``--interval`` seconds (a client polling, as the pages
and lab scripts do), or with ``--interval 0`` back to back (a closed loop that measures the
capacity of the machine, load generator included). Prints request count, errors and latency
percentiles. Target: no errors, p99 under 100 ms.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import statistics
import sys
import tempfile
import time
import uuid
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from tests.services import (  # noqa: E402
    ApiServer,
    create_postgres_database,
    delete_redis_keys,
    drop_postgres_database,
    run_cli,
)
from tests.synthetic import metadata_for, slim_tube_log  # noqa: E402


def seed(base: str, token: str, n_experiments: int = 20) -> tuple[list[int], list[int]]:
    headers = {"Authorization": f"Bearer {token}"}
    experiment_ids, job_ids = [], []
    with httpx.Client(base_url=base, headers=headers, timeout=60) as client:
        for i in range(n_experiments):
            raw, truth = slim_tube_log(n_points=300, seed=i, noise=0.01)
            r = client.post("/api/v1/experiments", files={"file": (f"run{i}.csv", raw)},
                            data={"metadata": json.dumps(metadata_for(truth, f"Run {i}"))})
            r.raise_for_status()
            experiment_ids.append(r.json()["id"])
            job = client.post(f"/api/v1/experiments/{experiment_ids[-1]}/fits",
                              json={"model": "slim_tube"})
            job.raise_for_status()
            job_ids.append(job.json()["job"]["id"])
    return experiment_ids, job_ids


class KeepAliveClient:
    """A minimal HTTP/1.1 keep-alive GET client on asyncio streams.

    httpx costs about a millisecond of CPU per request; on this 2-core machine the load
    generator shares the cores with the servers and PostgreSQL, so a lean client keeps the
    measurement about the server. Responses must carry Content-Length (the API's do).
    """

    def __init__(self, base: str, token: str) -> None:
        host, port = base.removeprefix("http://").split(":")
        self.host, self.port = host, int(port)
        self.headers = (f"Host: {host}:{port}\r\nAuthorization: Bearer {token}\r\n"
                        "Accept: application/json\r\n\r\n").encode()
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None

    async def get(self, path: str) -> tuple[int, bytes]:
        if self.writer is None:
            self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        self.writer.write(f"GET {path} HTTP/1.1\r\n".encode() + self.headers)
        head = await self.reader.readuntil(b"\r\n\r\n")
        status = int(head[9:12])
        length = 0
        for line in head.split(b"\r\n"):
            if line[:15].lower() == b"content-length:":
                length = int(line[15:])
        body = await self.reader.readexactly(length)
        return status, body

    async def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


async def client_loop(base: str, token: str, measure_from: float, deadline: float,
                      interval: float, experiment_ids: list[int], job_ids: list[int],
                      latencies: list[float], errors: list[str]) -> None:
    rng = random.Random(token)
    await asyncio.sleep(rng.uniform(0, interval))  # clients do not start in lockstep
    client = KeepAliveClient(base, token)
    try:
        while time.perf_counter() < deadline:
            choice = rng.random()
            if choice < 0.3:
                path = "/api/v1/experiments?limit=20"
            elif choice < 0.6:
                path = f"/api/v1/experiments/{rng.choice(experiment_ids)}"
            else:
                path = f"/api/v1/jobs/{rng.choice(job_ids)}"
            t0 = time.perf_counter()
            try:
                status, _body = await client.get(path)
                if status != 200:  # errors count during the warm-up too
                    errors.append(f"{status} {path}")
            except (OSError, asyncio.IncompleteReadError, ValueError) as exc:
                errors.append(f"{type(exc).__name__} {path}")
                await client.close()
                client = KeepAliveClient(base, token)
            elapsed = time.perf_counter() - t0
            if t0 >= measure_from:  # after the warm-up: connections opened, code paths hot
                latencies.append(elapsed)
            if interval:
                await asyncio.sleep(max(0.0, interval - elapsed))
    finally:
        await client.close()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--threads", type=int, default=None,
                        help="API_THREADS of the servers (default: the setting's default)")
    parser.add_argument("--warmup", type=float, default=5.0,
                        help="seconds of load before latencies are recorded")
    parser.add_argument("--interval", type=float, default=0.5,
                        help="seconds between one client's requests; 0 = back to back")
    args = parser.parse_args()
    admin_url = os.environ.get("DATABASE_URL")
    if not admin_url or not admin_url.startswith("postgres"):
        sys.exit("set DATABASE_URL to a PostgreSQL server (see the docstring)")
    tag = uuid.uuid4().hex[:8]
    folder = Path(tempfile.mkdtemp(prefix="slimtube-load-"))
    db_url = create_postgres_database(admin_url, f"slimtube_load_{tag}")
    env = dict(os.environ, DATABASE_URL=db_url, DATA_DIR=str(folder),
               CELERY_QUEUE=f"bench-load-{tag}")
    if args.threads:
        env["API_THREADS"] = str(args.threads)
    server = None
    try:
        run_cli(env, "migrate")
        run_cli(env, "users", "create", "--email", "load@lab.example", "--role", "staff",
                "--password-stdin", stdin="load-testing-passphrase\n")
        first = run_cli(env, "tokens", "create", "--email", "load@lab.example",
                        "--name", "client 0").strip()
        server = ApiServer(env, folder / "api.log", workers=args.workers)
        with httpx.Client(base_url=server.base_url,
                          headers={"Authorization": f"Bearer {first}"}) as admin:
            tokens = [first] + [admin.post("/api/v1/tokens", json={"name": f"client {i}"})
                                .json()["token"] for i in range(1, args.clients)]
        experiment_ids, job_ids = seed(server.base_url, tokens[0])
        latencies: list[float] = []
        errors: list[str] = []
        measure_from = time.perf_counter() + args.warmup
        deadline = measure_from + args.seconds

        async def run_all() -> None:
            await asyncio.gather(*(client_loop(server.base_url, t, measure_from, deadline,
                                               args.interval,
                                               experiment_ids, job_ids, latencies, errors)
                                   for t in tokens))

        asyncio.run(run_all())
        elapsed = args.seconds
        q = statistics.quantiles(latencies, n=100)
        pace = f"every {args.interval:g} s" if args.interval else "back to back"
        threads = env.get("API_THREADS", "default")
        print(f"{args.clients} clients ({pace}), {args.workers} uvicorn workers ({threads} "
              f"threads each), PostgreSQL, "
              f"{elapsed:.0f} s after {args.warmup:g} s warm-up: {len(latencies)} requests "
              f"({len(latencies) / elapsed:.0f}/s), {len(errors)} errors")
        print(f"latency p50 {q[49] * 1e3:.1f} ms, p90 {q[89] * 1e3:.1f} ms, "
              f"p99 {q[98] * 1e3:.1f} ms, max {max(latencies) * 1e3:.1f} ms (target p99 < 100 ms)")
        if errors:
            print("first errors:", errors[:5])
    finally:
        if server:
            server.stop()
        drop_postgres_database(admin_url, db_url)
        if env.get("BROKER_URL", "").startswith("redis"):
            delete_redis_keys(env["BROKER_URL"], f"*bench-load-{tag}*")


if __name__ == "__main__":
    main()
