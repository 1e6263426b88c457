"""Reaching the real services of the test machine: PostgreSQL, Redis, a worker process.

In CI (``CI=true``) a missing service is a failure; elsewhere the tests that need it skip
with the reason.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest

from backend.launcher import api_command, wait_until_up, worker_command

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")


def require(condition: bool, reason: str) -> None:
    """Fail in CI, skip elsewhere, when a real service the test needs is missing."""
    if condition:
        return
    if IN_CI:
        pytest.fail(f"required service unavailable in CI: {reason}", pytrace=False)
    pytest.skip(reason)


def _psycopg_url(url: str) -> str:
    return url.replace("postgresql+psycopg://", "postgresql://", 1)


def create_postgres_database(admin_url: str, name: str) -> str:
    import psycopg

    with psycopg.connect(_psycopg_url(admin_url), autocommit=True, connect_timeout=5) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    base = admin_url.rsplit("/", 1)[0]
    return f"{base}/{name}"


def drop_postgres_database(admin_url: str, url: str) -> None:
    import psycopg

    name = url.rsplit("/", 1)[1]
    with psycopg.connect(_psycopg_url(admin_url), autocommit=True, connect_timeout=5) as conn:
        conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def postgres_reachable(url: str) -> bool:
    import psycopg

    try:
        with psycopg.connect(_psycopg_url(url), connect_timeout=3):
            return True
    except psycopg.Error:
        return False


def redis_reachable(url: str) -> bool:
    import redis

    try:
        return bool(redis.Redis.from_url(url, socket_connect_timeout=2).ping())
    except redis.RedisError:
        return False


def delete_redis_keys(url: str, pattern: str) -> None:
    """Remove this test session's queues from the shared Redis."""
    import redis

    try:
        client = redis.Redis.from_url(url, socket_connect_timeout=2)
        for key in client.scan_iter(match=pattern):
            client.delete(key)
    except redis.RedisError:
        pass


def terminate(process: subprocess.Popen, timeout_s: float = 20.0) -> None:
    """SIGTERM, then SIGKILL if it has not exited within ``timeout_s``."""
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


class WorkerProcess:
    """A real ``celery worker`` subprocess sharing the tests' settings via the environment."""

    def __init__(self, log_path: Path, hostname: str, concurrency: int = 1,
                 env: dict[str, str] | None = None) -> None:
        self.log_path = log_path
        self._log = open(log_path, "wb")
        # Its own process group, so that kill() takes the pool processes down with it.
        self.process = subprocess.Popen(
            worker_command(concurrency=concurrency, hostname=hostname),
            stdout=self._log, stderr=subprocess.STDOUT, env=env or dict(os.environ),
            cwd=Path(__file__).resolve().parent.parent, start_new_session=True,
        )

    def wait_ready(self, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"worker exited early:\n{self.log()}")
            if b" ready." in self.log_path.read_bytes():
                return
            time.sleep(0.2)
        raise TimeoutError(f"worker not ready after {timeout_s} s:\n{self.log()}")

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")[-5000:]

    def stop(self) -> None:
        terminate(self.process)
        self._log.close()

    def kill(self) -> None:
        """SIGKILL the worker and its pool processes at once, as a machine failure would."""
        import signal

        os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait()
        self._log.close()


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ApiServer:
    """A real uvicorn process serving the app with the given environment."""

    def __init__(self, env: dict[str, str], log_path: Path, workers: int = 1) -> None:
        self.port = free_port()
        self.base_url = f"http://127.0.0.1:{self.port}"
        self.log_path = log_path
        self._log = open(log_path, "wb")
        self.process = subprocess.Popen(
            api_command("127.0.0.1", self.port, workers=workers), env=env,
            stdout=self._log, stderr=subprocess.STDOUT,
            cwd=Path(__file__).resolve().parent.parent)
        if not wait_until_up(f"{self.base_url}/api/v1/health", timeout_s=60):
            self.stop()
            raise RuntimeError(f"API server did not start:\n{log_path.read_text()[-3000:]}")

    def stop(self) -> None:
        terminate(self.process)
        self._log.close()


def run_cli(env: dict[str, str], *args: str, stdin: str | None = None) -> str:
    """``python -m backend ...`` in a subprocess; returns its standard output."""
    import sys

    done = subprocess.run([sys.executable, "-m", "backend", *args], input=stdin, env=env,
                          capture_output=True, text=True, cwd=Path(__file__).resolve().parent.parent)
    if done.returncode != 0:
        raise RuntimeError(f"python -m backend {' '.join(args)} failed:\n{done.stderr}")
    return done.stdout
