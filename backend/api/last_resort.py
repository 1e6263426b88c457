"""The last line of error handling: no exception leaves a request as a dropped connection.

Exception handlers cover the errors we know (validation, ingest, database down). Anything
else reaching this middleware is logged with its traceback and a request id, and answered
with a JSON 500 naming that id; the connection stays usable. A request-validation error
whose input holds a value JSON cannot carry (inf, NaN, bytes) is answered as a 422 with
those values written as text.
"""

from __future__ import annotations

import logging
import math
import secrets
from typing import Any

from fastapi import Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

log = logging.getLogger("backend.api")


class LastResort:
    """Pure ASGI middleware: a JSON 500 for anything the handlers did not answer."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, tracking_send)
        except Exception:
            error_id = secrets.token_hex(6)
            log.exception("unhandled error %s in %s %s", error_id, scope.get("method"),
                          scope.get("path"))
            if started:  # nothing else can be said once the answer has begun
                raise
            response = JSONResponse(
                {"detail": f"internal error {error_id}: the request could not be completed "
                           "and nothing from it was stored; the server log has the details"},
                status_code=500)
            await response(scope, receive, send)


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    return value


async def validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
    """FastAPI's 422 body, with values JSON cannot hold written as text."""
    detail = _json_safe(jsonable_encoder(exc.errors(), custom_encoder={
        bytes: lambda b: b.decode("utf-8", errors="replace")}))
    return JSONResponse({"detail": detail}, status_code=422)
