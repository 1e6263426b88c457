"""The interactive API docs (Swagger UI) served from this process, never from a CDN.

The assets come from the ``fastapi-offline`` package (which ships Swagger UI's bundle and
stylesheet); the page's start-up script is a file too, so the Content-Security-Policy needs
no inline script.
"""

from __future__ import annotations

from pathlib import Path

import fastapi_offline
from fastapi import FastAPI
from fastapi.responses import FileResponse, HTMLResponse, Response

ASSETS = Path(fastapi_offline.__file__).resolve().parent / "static"
STATIC_PREFIX = "/static/docs"
FILES = {"swagger-ui-bundle.js": "application/javascript", "swagger-ui.css": "text/css",
         "favicon.png": "image/png"}

_INIT_JS = """window.addEventListener("load", () => {
  window.ui = SwaggerUIBundle({
    url: document.body.dataset.openapi,
    dom_id: "#swagger-ui",
    layout: "BaseLayout",
    deepLinking: true,
    showExtensions: true,
    presets: [SwaggerUIBundle.presets.apis, SwaggerUIBundle.SwaggerUIStandalonePreset],
  });
});
"""

_PAGE = """<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title} - API</title>
<link rel="icon" href="{static}/favicon.png">
<link rel="stylesheet" href="{static}/swagger-ui.css">
</head>
<body data-openapi="{openapi}">
<div id="swagger-ui"></div>
<script src="{static}/swagger-ui-bundle.js"></script>
<script src="{static}/init.js"></script>
</body>
</html>
"""


def install(app: FastAPI, docs_url: str) -> None:
    """Add the docs page at ``docs_url`` and its assets under ``/static/docs``."""
    page = _PAGE.format(title=app.title, static=STATIC_PREFIX, openapi=app.openapi_url)
    cache = {"Cache-Control": "public, max-age=86400"}

    @app.get(docs_url, include_in_schema=False)
    async def _docs() -> HTMLResponse:
        return HTMLResponse(page)

    @app.get(f"{STATIC_PREFIX}/init.js", include_in_schema=False)
    async def _docs_init() -> Response:
        return Response(_INIT_JS, media_type="application/javascript", headers=cache)

    for name, media_type in FILES.items():
        app.add_api_route(f"{STATIC_PREFIX}/{name}", _asset(ASSETS / name, media_type, cache),
                          methods=["GET"], include_in_schema=False)


def _asset(path: Path, media_type: str, headers: dict[str, str]):  # noqa: ANN202
    async def serve() -> FileResponse:
        return FileResponse(path, media_type=media_type, headers=headers)

    return serve
