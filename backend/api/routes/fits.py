"""Model fits: queue a fit of an experiment's curve, read fit results."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Response, status
from sqlalchemy import select

from backend.api.deps import CurrentUser, SessionDep, StaffUser
from backend.api.routes.experiments import get_or_404
from backend.api.routes.jobs import job_out
from backend.api.schemas.common import ResourceId
from backend.api.schemas.fits import FitOut, FitRequest
from backend.api.schemas.jobs import JobAccepted
from backend.crud import jobs as jobs_crud
from backend.db.models import FitResult

router = APIRouter(tags=["fits"])


@router.post(
    "/experiments/{experiment_id}/fits",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=JobAccepted,
    operation_id="create_fit",
    responses={503: {"description": "The job queue is unavailable; no job was created"}},
)
def create_fit(session: SessionDep, user: StaffUser, experiment_id: ResourceId, request: FitRequest,
               response: Response) -> JobAccepted:
    """Queue a fit of a model to the experiment's K/K0 curve; poll the job URL for the result."""
    experiment = get_or_404(session, experiment_id)
    job = jobs_crud.submit(session, kind="fit", task_name="worker.tasks.run_fit",
                           parameters=request.model_dump(mode="json"),
                           experiment_id=experiment.id, owner_id=user.id)
    url = f"/api/v1/jobs/{job.id}"
    response.headers["Location"] = url
    return JobAccepted(job=job_out(session, job), job_url=url)


@router.get("/experiments/{experiment_id}/fits", response_model=list[FitOut],
            operation_id="list_experiment_fits")
def list_fits(session: SessionDep, _user: CurrentUser, experiment_id: ResourceId) -> list[FitOut]:
    experiment = get_or_404(session, experiment_id)
    rows = session.scalars(select(FitResult).where(FitResult.experiment_id == experiment.id)
                           .order_by(FitResult.id)).all()
    return [FitOut.model_validate(r) for r in rows]


@router.get("/fits/{fit_id}", response_model=FitOut, operation_id="get_fit")
def get_fit(session: SessionDep, _user: CurrentUser, fit_id: ResourceId) -> FitOut:
    fit = session.get(FitResult, fit_id)
    if fit is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"fit {fit_id} not found")
    return FitOut.model_validate(fit)
