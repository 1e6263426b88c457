"""Liveness and readiness: can the API reach its database and broker?"""

from __future__ import annotations

from fastapi import APIRouter, Response, status
from sqlalchemy import text

from backend import queue
from backend.api.deps import SessionDep, SettingsDep

router = APIRouter(tags=["health"])


@router.get("/health", operation_id="get_health")
def health(session: SessionDep, settings: SettingsDep, response: Response) -> dict[str, str]:
    checks = {"database": "ok", "broker": "ok"}
    try:
        session.execute(text("SELECT 1"))
    except Exception as exc:  # report, do not raise: this is the diagnostic endpoint
        checks["database"] = f"unreachable: {type(exc).__name__}"
    try:
        queue.check_broker()
    except Exception as exc:
        checks["broker"] = f"unreachable: {type(exc).__name__}"
    if any(v != "ok" for v in checks.values()):
        response.status_code = status.HTTP_503_SERVICE_UNAVAILABLE
    return checks
