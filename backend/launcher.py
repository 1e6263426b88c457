"""Start the whole product on one machine: migrations, API server and one Celery worker.

Both children share the settings (one data directory), are watched, and are stopped
together on Ctrl-C or SIGTERM, or when either of them dies.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import urllib.request

from backend.db.migrate import upgrade
from backend.settings import get_settings


def worker_command(concurrency: int = 1, hostname: str = "worker@%h") -> list[str]:
    return [sys.executable, "-m", "celery", "-A", "worker.celery_app", "worker",
            "--loglevel=INFO", f"--concurrency={concurrency}", "-n", hostname,
            "--without-gossip", "--without-mingle"]


def api_command(host: str, port: int, workers: int = 1) -> list[str]:
    return [sys.executable, "-m", "uvicorn", "backend.main:create_app", "--factory",
            "--host", host, "--port", str(port), "--workers", str(workers)]


def wait_until_up(url: str, timeout_s: float = 60.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=2):
                return True
        except OSError:
            time.sleep(0.2)
    return False


def serve(host: str = "127.0.0.1", port: int = 8000) -> int:
    settings = get_settings()
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, DATA_DIR=str(settings.data_dir.resolve()))
    upgrade(settings.sqlalchemy_url)
    hint = "" if _has_users() else (
        "\n  No users yet. Create the first admin (you will be asked for a password):\n"
        "    .venv/bin/python -m backend users create --email you@lab.example --role admin\n")
    children = [
        subprocess.Popen(api_command(host, port), env=env),
        subprocess.Popen(worker_command(), env=env),
    ]
    stopping = False

    def stop(*_args: object) -> None:
        nonlocal stopping
        stopping = True

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    url = f"http://{host}:{port}/"
    if wait_until_up(f"{url}api/v1/health"):
        print(f"\n  Slim-tube service running at {url}  (API docs: {url}api/v1/docs)\n"
              f"  Data directory: {settings.data_dir.resolve()}\n{hint}  Press Ctrl-C to stop.\n",
              flush=True)
    try:
        while not stopping and all(c.poll() is None for c in children):
            time.sleep(0.3)
    finally:
        for child in children:
            if child.poll() is None:
                child.send_signal(signal.SIGTERM)
        for child in children:
            try:
                child.wait(timeout=15)
            except subprocess.TimeoutExpired:
                child.kill()
        print("stopped", flush=True)
    failed = [c for c in children if c.returncode not in (0, -signal.SIGTERM, None)]
    return 1 if failed and not stopping else 0


def _has_users() -> bool:
    from sqlalchemy import exists, select

    from backend.db.session import session_factory
    from backend.db.tables import User

    with session_factory()() as session:
        return bool(session.scalar(select(exists().where(User.id.is_not(None)))))
