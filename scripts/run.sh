#!/usr/bin/env bash
# Install into .venv and start the whole product on embedded defaults: SQLite database and
# filesystem broker under ./var (override with DATA_DIR, DATABASE_URL, BROKER_URL), the API
# with its pages, and one Celery worker. Prints the URL; Ctrl-C stops everything.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3.11}
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e .
exec .venv/bin/python -m backend serve "$@"
