"""Every page and the API docs load with the Content-Security-Policy enforced, with no
request leaving the server's origin and no console error (issue 15, item 6)."""

from __future__ import annotations

import json
import re

from backend.api.security_headers import CONTENT_SECURITY_POLICY
from tests.synthetic import metadata_for, slim_tube_log

ROUTES = ["/experiments", "/experiments/{id}", "/upload", "/runs/new", "/runs", "/sweeps",
          "/prediction"]


def test_every_page_loads_under_the_policy(open_page, api) -> None:
    raw, truth = slim_tube_log(n_points=200)
    experiment = api("staff").post(
        "/experiments", files={"file": ("csp.csv", raw, "text/csv")},
        data={"metadata": json.dumps(metadata_for(truth, "csp"))}).json()
    bp = open_page("staff")
    seen_policies = []
    bp.page.on("response", lambda r: seen_policies.append(
        r.headers.get("content-security-policy")) if r.request.resource_type == "document" else None)
    for route in ROUTES:
        bp.goto(route.format(id=experiment["id"]))
    bp.page.reload()
    bp.wait_state("ready")
    assert seen_policies and all(p == CONTENT_SECURITY_POLICY for p in seen_policies)
    assert bp.console.errors == []  # nothing the pages need was refused
    # the policy is enforced: an inline script is refused (and reported on the console)
    blocked = bp.page.evaluate("""() => { window.__ran = false; const s = document.createElement('script');
        s.textContent = 'window.__ran = true'; document.body.append(s); return window.__ran; }""")
    assert blocked is False
    bp.console.allowed.append(re.compile("Content Security Policy"))


def test_api_docs_render_from_local_assets(open_page, live_server) -> None:
    bp = open_page(None)
    requests = []
    bp.page.on("request", lambda r: requests.append(r.url))
    response = bp.page.goto(f"{live_server.base_url}/api/v1/docs")
    assert response.headers["content-security-policy"] == CONTENT_SECURITY_POLICY
    bp.page.wait_for_selector(".opblock", timeout=20_000)  # operations drawn: the UI ran
    assert bp.page.locator(".opblock").count() > 40
    assert requests and all(u.startswith(live_server.base_url) for u in requests), requests
    assert any(u.endswith("/static/docs/swagger-ui-bundle.js") for u in requests)
