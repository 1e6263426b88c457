"""The FastAPI application: routers under /api/v1, error handlers, static pages."""

from __future__ import annotations

import re
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

import anyio
from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse, Response
from fastapi.routing import APIRoute
from fastapi.staticfiles import StaticFiles
from sqlalchemy.exc import OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match, Mount
from starlette.types import Scope

from backend import __version__
from backend.api import docs_page
from backend.api.last_resort import LastResort, validation_error
from backend.api.routes import (
    auth,
    calibrations,
    comparisons,
    experiments,
    fits,
    health,
    jobs,
    joint_fits,
    literature,
    models,
    simulations,
    sweeps,
    tokens,
    users,
)
from backend.api.schemas.common import ErrorBody
from backend.api.security_headers import SecurityHeaders
from backend.api.upload_limit import UploadSizeLimit
from backend.crud.jobs import BrokerUnavailable
from backend.crud.quotas import QuotaExceeded
from backend.ingest.errors import IngestError
from backend.ingest.units import registry as units_registry
from backend.settings import Settings, get_settings

FRONTEND_DIR = Path(__file__).resolve().parent.parent / "frontend"
API_PREFIX = "/api/v1"


# Every operation may answer with an error body {"detail": ...}; documented once here.
ERROR_RESPONSES: dict[int | str, dict] = {
    "4XX": {"model": ErrorBody, "description": "The request cannot be served; detail says why "
            "(401 not signed in, 403 role too low, 404 not found, 422 invalid input)"},
    503: {"model": ErrorBody, "description": "The database or the job queue is unavailable"},
}


def _operation_id(route: APIRoute) -> str:
    return route.name


def _lifespan(settings: Settings):  # noqa: ANN202
    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        # Fewer request threads than AnyIO's default 40: with many more runnable threads
        # than cores, each waits its turn for the GIL and the tail latency grows.
        anyio.to_thread.current_default_thread_limiter().total_tokens = settings.api_threads
        # Build the units registry (about a second) before the first upload needs it.
        await anyio.to_thread.run_sync(units_registry)
        yield

    return lifespan


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()
    app = FastAPI(
        lifespan=_lifespan(settings),
        title="Slim-tube asphaltene service",
        version=__version__,
        description="Upload slim-tube pressure logs, derive permeability-impairment curves, "
        "fit deposition models on a job queue.",
        openapi_url=f"{API_PREFIX}/openapi.json",
        docs_url=None,  # served by backend.api.docs_page from local assets
        redoc_url=None,
        generate_unique_id_function=_operation_id,
    )
    for module in (auth, users, tokens, experiments, fits, models, comparisons, joint_fits,
                   literature, simulations, sweeps, calibrations, jobs, health):
        app.include_router(module.router, prefix=API_PREFIX, responses=ERROR_RESPONSES)

    @app.exception_handler(IngestError)
    async def _ingest_error(_request: Request, exc: IngestError) -> JSONResponse:
        return JSONResponse({"detail": exc.to_detail()}, status_code=exc.status_code)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException) -> Response:
        if exc.status_code == 405:
            # Starlette names only the first route of the path in Allow; list them all.
            allowed = _allowed_methods(app, request.url.path)
            return JSONResponse({"detail": "Method Not Allowed"}, status_code=405,
                                headers={"Allow": ", ".join(allowed)})
        return await http_exception_handler(request, exc)

    @app.exception_handler(OperationalError)
    async def _database_down(_request: Request, exc: OperationalError) -> JSONResponse:
        return JSONResponse(
            {"detail": "the database is unavailable; nothing from this request was stored, "
                       "try again shortly"}, status_code=503, headers={"Retry-After": "5"})

    @app.exception_handler(QuotaExceeded)
    async def _over_quota(_request: Request, exc: QuotaExceeded) -> JSONResponse:
        return JSONResponse({"detail": exc.detail()}, status_code=429)

    @app.exception_handler(BrokerUnavailable)
    async def _broker_down(_request: Request, exc: BrokerUnavailable) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=503, headers={"Retry-After": "30"})

    app.add_exception_handler(RequestValidationError, validation_error)
    app.add_middleware(UploadSizeLimit, max_bytes=settings.max_upload_bytes, path_limits={
        f"{API_PREFIX}/experiments/batch": max(settings.batch_max_bytes, settings.max_upload_bytes)})
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["*"], allow_headers=["*"])
    app.add_middleware(LastResort)  # sees every error the others let by
    app.add_middleware(SecurityHeaders)  # outermost: on every answer, a last-resort 500 too
    docs_page.install(app, f"{API_PREFIX}/docs")
    _mount_frontend(app)
    return app


def _allowed_methods(app: FastAPI, path: str) -> list[str]:
    """Every method the API document declares for ``path`` (routers nest their routes, so
    the document, not ``app.routes``, is the one flat list of operations)."""
    table = getattr(app.state, "allowed_methods", None)
    if table is None:
        table = [(_path_pattern(template, item), {method.upper() for method in item})
                 for template, item in app.openapi()["paths"].items()]
        app.state.allowed_methods = table
    return sorted({m for pattern, methods in table if pattern.match(path) for m in methods})


def _path_pattern(template: str, item: dict) -> re.Pattern[str]:
    """A regex for a path template; integer parameters match digits only, as they route."""
    integers = {p["name"] for op in item.values() for p in op.get("parameters", [])
                if p["in"] == "path" and p.get("schema", {}).get("type") == "integer"}
    parts = re.split(r"\{([^}]+)\}", template)
    regex = "".join(re.escape(part) if k % 2 == 0 else ("[0-9]+" if part in integers else "[^/]+")
                    for k, part in enumerate(parts))
    return re.compile(f"^{regex}$")


def _mount_frontend(app: FastAPI) -> None:
    import plotly

    plotly_js = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"

    @app.get("/static/plotly.min.js", include_in_schema=False)
    def _plotly() -> Response:
        # Served from the installed plotly package: the pages never load from a CDN.
        return Response(plotly_js.read_bytes(), media_type="application/javascript",
                        headers={"Cache-Control": "public, max-age=86400"})

    if FRONTEND_DIR.is_dir():
        app.router.routes.append(
            _PagesMount("/", StaticFiles(directory=FRONTEND_DIR, html=True), name="frontend"))


class _PagesMount(Mount):
    """The pages at ``/``, never answering for ``/api/...``: an API path with the wrong
    method stays the API's 405 (with its own ``Allow``), an unknown one the API's 404."""

    def matches(self, scope: Scope) -> tuple[Match, Scope]:
        if scope.get("path", "").startswith(API_PREFIX + "/"):
            return Match.NONE, {}
        return super().matches(scope)
