"""``migrate`` and ``users create`` with a DATA_DIR that does not exist yet (item 9)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from tests.conftest import REPO_ROOT


def _cli(env: dict[str, str], *args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "backend", *args], input=stdin, env=env,
                          capture_output=True, text=True, cwd=REPO_ROOT)


def _embedded_env(data_dir: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "BROKER_URL")}
    return {**env, "DATA_DIR": str(data_dir)}


def test_commands_create_a_missing_data_dir(tmp_path: Path) -> None:
    migrated = _embedded_env(tmp_path / "a" / "new" / "data")
    done = _cli(migrated, "migrate")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "a" / "new" / "data" / "slimtube.sqlite3").is_file()
    fresh = _embedded_env(tmp_path / "b" / "data")
    done = _cli(fresh, "users", "create", "--email", "first@lab.example", "--role", "admin",
                "--password-stdin", stdin="a-long-enough-passphrase\n")
    assert done.returncode == 0, done.stderr
    assert "created admin first@lab.example" in done.stdout


def test_an_unusable_data_dir_is_named(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    done = _cli(_embedded_env(blocker / "data"), "migrate")
    assert done.returncode == 2
    assert "error: the database folder" in done.stderr and str(blocker / "data") in done.stderr
    assert "Traceback" not in done.stderr
