#!/usr/bin/env bash
# Install the project with its test dependencies into .venv, check lint (ruff) and types (mypy),
# and run the whole test suite.
# Extra arguments go to pytest. CI calls this through .ci/run with DATABASE_URL and
# BROKER_URL pointing at PostgreSQL and Redis; without them the suite uses SQLite and a
# filesystem broker, and the integration tests skip with the reason.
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
exec .venv/bin/python -m pytest "$@"
