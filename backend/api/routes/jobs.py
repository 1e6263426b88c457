"""Jobs: status and progress of queued work, and cancellation."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, status

from backend.api.deps import CurrentUser, SessionDep, SettingsDep, StaffUser, may_manage
from backend.api.schemas.common import MAX_ID, Page, ResourceId
from backend.api.schemas.jobs import JobOut
from backend.api.submission import job_out
from backend.crud import jobs as crud
from backend.db.tables import Job, JobStatus
from backend.specs.text import Line

router = APIRouter(prefix="/jobs", tags=["jobs"])


def get_job_or_404(session: SessionDep, job_id: ResourceId) -> Job:
    job = session.get(Job, job_id)
    if job is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"job {job_id} not found")
    return job


@router.get("", response_model=Page[JobOut], operation_id="list_jobs")
def list_jobs(
    session: SessionDep,
    _user: CurrentUser,
    settings: SettingsDep,
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=MAX_ID)] = 0,
    status_: Annotated[JobStatus | None, Query(alias="status")] = None,
    kind: Annotated[Line | None, Query(max_length=32)] = None,
    experiment_id: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None,
) -> Page[JobOut]:
    limit = min(limit, settings.page_size_max)
    rows, total = crud.list_jobs(session, limit=limit, offset=offset,
                                 status=status_.value if status_ else None, kind=kind,
                                 experiment_id=experiment_id)
    return Page(items=[job_out(session, j) for j in rows], total=total, limit=limit,
                offset=offset)


@router.get("/{job_id}", response_model=JobOut, operation_id="get_job")
def get_job(session: SessionDep, _user: CurrentUser, job_id: ResourceId) -> JobOut:
    return job_out(session, get_job_or_404(session, job_id))


@router.post("/{job_id}/cancel", response_model=JobOut, operation_id="cancel_job",
             responses={403: {"description": "Another user's job"},
                        409: {"description": "The job has already finished"}})
def cancel_job(session: SessionDep, user: StaffUser, job_id: ResourceId) -> JobOut:
    """Cancel a queued job at once, or ask a running one to stop at its next check.

    Staff cancel their own jobs; admins anyone's.
    """
    job = get_job_or_404(session, job_id)
    if not may_manage(user, job.owner_id):
        raise HTTPException(status.HTTP_403_FORBIDDEN,
                            f"job {job_id} belongs to another user; only an admin may cancel it")
    if JobStatus(job.status).is_final:
        raise HTTPException(status.HTTP_409_CONFLICT,
                            f"job {job_id} has already finished with status {job.status}")
    return job_out(session, crud.request_cancel(session, job))
