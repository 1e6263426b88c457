#!/usr/bin/env bash
# Install the project with its test dependencies into .venv, check lint (ruff) and types (mypy),
# and run the whole test suite.
# Without arguments the suite runs in two phases: tests/unit (numerics, models, ingestion: no
# database, broker, server or browser) on every core with pytest-xdist, one file per worker so
# that a module's fixtures are computed once; then everything else in two processes side by
# side, the browser tests and the rest (API, database, fuzz, integration, worker), each with
# its own database, data directory, task queue and servers on free ports (tests/conftest.py),
# the browser run's report printed after the other's; the database-fault tests, which restart
# the PostgreSQL server under every process, run alone after both. Both phases run and the
# first failing one sets the exit status. Extra options for both: PYTEST_ADDOPTS;
# TEST_WORKERS sets the first phase's processes (default: the CPU count). Arguments, if
# given, go to a single pytest run instead.
# CI calls this through .ci/run with DATABASE_URL and BROKER_URL pointing at PostgreSQL and
# Redis; without them the suite uses SQLite and a filesystem broker, and the integration
# tests skip with the reason.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3.11}
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
# Browser tests drive Debian's chromium (never a downloaded browser); the proxy test runs
# Debian's caddy (the compose stack's TLS proxy).
# Each package on its own, so that a missing caddy cannot stop chromium (the proxy test then
# names what is missing).
apt_install() {
    apt-get install -y --no-install-recommends "$1" || { apt-get update && apt-get install -y --no-install-recommends "$1"; }
}
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    [ -x /usr/bin/chromium ] || apt_install chromium
    command -v caddy >/dev/null || apt_install caddy || echo "caddy could not be installed: the proxy test will say so" >&2
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
# Lint and types first (seconds): a failure here stops the run before the suite starts.
# LINT=0 skips them (e.g. while iterating on one test file).
if [ "${LINT:-1}" != 0 ]; then
    .venv/bin/ruff check .
    .venv/bin/mypy
fi
if [ $# -gt 0 ]; then
    exec .venv/bin/python -m pytest "$@"
fi
rc=0
keep_first_failure() { [ "$rc" != 0 ] || rc=$1; }
# one BLAS thread per worker process (tests/conftest.py does the same for numba)
OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 \
    .venv/bin/python -m pytest -n "${TEST_WORKERS:-$(nproc)}" --dist loadfile tests/unit \
    || keep_first_failure $?
# (one process after the other: 750 s; side by side: 590 s, 2026-12-20)
FAULTS=tests/integration/test_database_faults.py
browser_log=$(mktemp)
.venv/bin/python -m pytest tests/browser >"$browser_log" 2>&1 &
browser=$!
.venv/bin/python -m pytest --ignore=tests/unit --ignore=tests/browser --ignore="$FAULTS" \
    || keep_first_failure $?
wait "$browser" || keep_first_failure $?
cat "$browser_log"
rm -f "$browser_log"
.venv/bin/python -m pytest "$FAULTS" || keep_first_failure $?
exit "$rc"
