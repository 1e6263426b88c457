"""The run command's launcher on embedded defaults: API, worker and pages come up, a fit
runs end to end on the filesystem broker and SQLite, and Ctrl-C stops everything."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

from tests.conftest import EXAMPLES, REPO_ROOT


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_runs_a_fit_on_embedded_defaults_and_stops_on_ctrl_c(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items()
           if k not in ("DATABASE_URL", "BROKER_URL", "CELERY_QUEUE")}
    env["DATA_DIR"] = str(tmp_path / "data")
    admin = subprocess.run(
        [sys.executable, "-m", "backend", "users", "create", "--email", "first@lab.example",
         "--role", "admin", "--password-stdin"], input="a long enough passphrase\n",
        cwd=REPO_ROOT, env=env, capture_output=True, text=True, check=True)
    assert "created admin first@lab.example" in admin.stdout
    token = subprocess.run(
        [sys.executable, "-m", "backend", "tokens", "create", "--email", "first@lab.example",
         "--name", "smoke"], cwd=REPO_ROOT, env=env, capture_output=True, text=True,
        check=True).stdout.strip()
    port = _free_port()
    log = open(tmp_path / "serve.log", "wb")
    process = subprocess.Popen([sys.executable, "-m", "backend", "serve", "--port", str(port)],
                               cwd=REPO_ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while b"running at" not in (tmp_path / "serve.log").read_bytes():
            assert process.poll() is None, (tmp_path / "serve.log").read_text()
            assert time.monotonic() < deadline, "service did not start in 60 s"
            time.sleep(0.2)
        with httpx.Client(base_url=base, timeout=30,
                          headers={"Authorization": f"Bearer {token}"}) as client:
            assert "Slim-tube" in client.get("/").text
            assert httpx.get(f"{base}/api/v1/experiments").status_code == 401
            assert client.get("/static/plotly.min.js").status_code == 200
            example = EXAMPLES / "synthetic_1_plain_minutes_psi.csv"
            created = client.post("/api/v1/experiments",
                                  files={"file": (example.name, example.read_bytes())},
                                  data={"metadata": json.dumps({"name": "smoke"})})
            assert created.status_code == 201, created.text
            job_url = client.post(f"/api/v1/experiments/{created.json()['id']}/fits",
                                  json={"model": "slim_tube"}).json()["job_url"]
            deadline = time.monotonic() + 60
            while (job := client.get(job_url).json())["status"] in ("queued", "running"):
                assert time.monotonic() < deadline, job
                time.sleep(0.2)
            assert job["status"] == "succeeded", job["error"]
        assert (tmp_path / "data" / "slimtube.sqlite3").exists()
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=40) == 0
        assert b"stopped" in (tmp_path / "serve.log").read_bytes()
    finally:
        if process.poll() is None:
            process.kill()
        log.close()
    # Nothing left listening on the port.
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", port)) != 0
