"""Security headers on pages, API answers and errors; docs assets served locally (item 6)."""

from __future__ import annotations

import re

from backend.api.security_headers import HEADERS


def test_headers_on_pages_api_and_errors(anon_client, client) -> None:
    for response in (anon_client.get("/"), anon_client.get("/api/v1/health"),
                     anon_client.get("/api/v1/experiments"),  # 401
                     client.get("/api/v1/experiments/999999"),  # 404
                     anon_client.get("/static/plotly.min.js"), anon_client.get("/api/v1/docs")):
        for name, value in HEADERS.items():
            assert response.headers.get(name) == value, (response.url, name)
    policy = HEADERS["Content-Security-Policy"]
    assert "frame-ancestors 'none'" in policy and "script-src 'self'" in policy
    assert "http" not in policy and "*" not in policy  # nothing from elsewhere


def test_docs_page_loads_only_local_assets(anon_client) -> None:
    page = anon_client.get("/api/v1/docs")
    assert page.status_code == 200
    sources = re.findall(r'(?:src|href)="([^"]+)"', page.text)
    assert sources and all(s.startswith("/") for s in sources), sources
    assert "<script>" not in page.text  # no inline script: the policy forbids it
    for source in sources:
        asset = anon_client.get(source)
        assert asset.status_code == 200 and len(asset.content) > 100, source
    bundle = anon_client.get("/static/docs/swagger-ui-bundle.js")
    assert bundle.headers["content-type"].startswith("application/javascript")
    assert "SwaggerUIBundle" in bundle.text[:5000] or "SwaggerUIBundle" in bundle.text
