"""Model fits: queue a fit of an experiment's curve, read fit results (JSON or CSV)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Response, status
from sqlalchemy import select

from backend import queue
from backend.api.csv_export import csv_response, parameters_csv
from backend.api.deps import CurrentUser, SessionDep, StaffUser
from backend.api.lookups import experiment_or_404
from backend.api.schemas.common import ResourceId
from backend.api.schemas.fits import FitOut
from backend.api.schemas.jobs import JobAccepted
from backend.api.submission import accept_job, require_conditions, require_segment
from backend.crud import reports
from backend.db.tables import FitResult
from backend.specs.fits import FitRequest

router = APIRouter(tags=["fits"])

@router.post(
    "/experiments/{experiment_id}/fits",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=JobAccepted,
    operation_id="create_fit",
)
def create_fit(session: SessionDep, user: StaffUser, experiment_id: ResourceId,
               request: FitRequest, response: Response) -> JobAccepted:
    """Queue a fit of a model to the experiment's K/K0 curve; poll the job URL for the result."""
    experiment = experiment_or_404(session, experiment_id)
    require_conditions(experiment, request.model, request.x_unit, "model")
    require_segment(experiment, request.segment)
    return accept_job(session, response, kind="fit", task=queue.TASK_FIT,
                 parameters=request.model_dump(mode="json"), owner_id=user.id,
                 experiment_id=experiment.id)


@router.get("/experiments/{experiment_id}/fits", response_model=list[FitOut],
            operation_id="list_experiment_fits")
def list_fits(session: SessionDep, _user: CurrentUser, experiment_id: ResourceId) -> list[FitOut]:
    experiment = experiment_or_404(session, experiment_id)
    rows = session.scalars(select(FitResult).where(FitResult.experiment_id == experiment.id)
                           .order_by(FitResult.id)).all()
    return [FitOut.model_validate(r) for r in rows]


@router.get("/fits/{fit_id}", response_model=FitOut, operation_id="get_fit",
            responses={200: {"content": {"text/csv": {}},
                             "description": "JSON report, or its parameter table as CSV"}})
def get_fit(session: SessionDep, _user: CurrentUser, fit_id: ResourceId,
            format: Annotated[Literal["json", "csv"], Query()] = "json") -> FitOut | Response:
    fit = session.get(FitResult, fit_id)
    if fit is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"fit {fit_id} not found")
    if format == "csv":
        text = parameters_csv(reports.parameter_rows(fit.report),
                              {"fit_id": fit.id, "experiment_id": fit.experiment_id,
                               "model": fit.model})
        return csv_response(text, f"fit-{fit.id}.csv")
    return FitOut.model_validate(fit)

