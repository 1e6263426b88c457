"""The compose stack's TLS proxy (deploy/Caddyfile) in front of a live API: HTTPS with HSTS,
plain HTTP redirected, and a browser session (Secure cookie) that stays signed in (item 9).
Runs Debian's caddy; skipped where it is not installed."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import httpx
import pytest

from tests.conftest import REPO_ROOT
from tests.services import ApiServer, free_port, require, terminate

CADDYFILE = REPO_ROOT / "deploy" / "Caddyfile"


@pytest.fixture(scope="module")
def proxied(migrated, accounts, tmp_path_factory):
    require(shutil.which("caddy") is not None, "caddy is not installed (apt-get install caddy)")
    require(shutil.which("openssl") is not None, "openssl is not installed")
    folder = tmp_path_factory.mktemp("proxy")
    cert, key = folder / "server.crt", folder / "server.key"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2",
                    "-subj", "/CN=localhost", "-addext", "subjectAltName=DNS:localhost",
                    "-keyout", str(key), "-out", str(cert)], check=True, capture_output=True)
    api = ApiServer(dict(os.environ), folder / "api.log")
    http_port, https_port = free_port(), free_port()
    env = dict(os.environ, SLIMTUBE_HOST="localhost", TLS_CERT_FILE=str(cert),
               TLS_KEY_FILE=str(key), API_UPSTREAM=f"127.0.0.1:{api.port}",
               HTTP_PORT=str(http_port), HTTPS_PORT=str(https_port), XDG_DATA_HOME=str(folder),
               XDG_CONFIG_HOME=str(folder))
    log = open(folder / "caddy.log", "wb")
    caddy = subprocess.Popen(["caddy", "run", "--config", str(CADDYFILE), "--adapter",
                              "caddyfile"], env=env, stdout=log, stderr=subprocess.STDOUT)
    base = f"https://localhost:{https_port}"
    try:
        deadline = time.monotonic() + 20
        while True:
            try:
                httpx.get(f"{base}/api/v1/health", verify=str(cert), timeout=2)
                break
            except httpx.HTTPError:
                if time.monotonic() > deadline or caddy.poll() is not None:
                    raise RuntimeError((folder / "caddy.log").read_text()[-3000:]) from None
                time.sleep(0.2)
        yield base, f"http://localhost:{http_port}", str(cert)
    finally:
        terminate(caddy)
        log.close()
        api.stop()


def test_https_with_hsts_and_the_apps_headers(proxied) -> None:
    base, _http, cert = proxied
    response = httpx.get(f"{base}/api/v1/health", verify=cert)
    assert response.status_code == 200
    assert response.headers["strict-transport-security"].startswith("max-age=31536000")
    assert "frame-ancestors 'none'" in response.headers["content-security-policy"]


def test_plain_http_redirects_to_https(proxied) -> None:
    base, http_base, _cert = proxied
    response = httpx.get(f"{http_base}/experiments?x=1", follow_redirects=False)
    assert response.status_code in (301, 308)
    location = response.headers["location"]
    assert location.startswith("https://localhost") and location.endswith("/experiments?x=1")


def test_a_browser_stays_signed_in_through_the_proxy(proxied, accounts) -> None:
    base, _http, cert = proxied
    staff = accounts["staff"]
    with httpx.Client(base_url=base, verify=cert) as browser:
        response = browser.post("/api/v1/auth/login",
                                json={"email": staff.email, "password": staff.password})
        assert response.status_code == 200, response.text
        assert "secure" in response.headers["set-cookie"].lower()
        me = browser.get("/api/v1/auth/me")  # the Secure cookie is sent back over HTTPS
        assert me.status_code == 200 and me.json()["email"] == staff.email


def test_compose_stack_runs_the_proxy_and_hides_the_api() -> None:
    compose = (REPO_ROOT / "docker-compose.yml").read_text()
    assert "image: caddy:2" in compose and "./deploy/Caddyfile:/etc/caddy/Caddyfile:ro" in compose
    assert "${SLIMTUBE_HOST:?" in compose and "${TLS_CERT_DIR:?" in compose
    api = compose.split("\n  api:\n", 1)[1].split("\n  proxy:\n", 1)[0]
    assert "ports:" not in api and "--proxy-headers" in api  # reached only via the proxy
    assert Path(CADDYFILE).read_text().count("Strict-Transport-Security") == 1
