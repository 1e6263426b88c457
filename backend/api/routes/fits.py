"""Model fits: queue a fit of an experiment's curve, read fit results (JSON or CSV)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Response, status
from sqlalchemy import select

from backend.api.content_disposition import attachment
from backend.api.csv_export import rows_to_csv
from backend.api.deps import CurrentUser, SessionDep, StaffUser
from backend.api.routes.experiments import get_or_404
from backend.api.routes.jobs import job_out
from backend.api.schemas.common import ResourceId
from backend.api.schemas.fits import FitOut, FitRequest
from backend.api.schemas.jobs import JobAccepted
from backend.crud import experiments as experiments_crud
from backend.crud import jobs as jobs_crud
from backend.db.tables import Experiment, FitResult
from worker.models import missing_conditions

router = APIRouter(tags=["fits"])

# An empty ci95 cell with ci95_*_bounded "false" is a profile interval open on that side (it runs
# to the parameter's bound); empty with no interval_method means no interval was reported.
PARAMETER_CSV_COLUMNS = ("name", "value", "stderr", "ci95_low", "ci95_high", "unit", "fixed",
                         "identifiable", "interval_method", "ci95_low_bounded", "ci95_high_bounded")


def require_conditions(experiment: Experiment, model: str, x_unit: str, field: str) -> None:
    """422 at submission when the experiment lacks what the model needs (e.g. the rate)."""
    lacking = missing_conditions(model, experiments_crud.conditions(experiment), x_unit)
    if lacking:
        raise HTTPException(422, {
            "message": f"model {model} needs {', '.join(lacking)}, which experiment "
                       f"{experiment.id} does not have", "field": field,
            "expected": "an experiment whose metadata gives these conditions"})


def require_segment(experiment: Experiment, segment: int | None) -> None:
    """422 at submission for a segment index the experiment does not have."""
    if segment is None:
        return
    try:
        experiments_crud.segment_of(experiment, segment)
    except ValueError as exc:
        raise HTTPException(422, {"message": str(exc), "field": "segment",
                                  "expected": "an index listed in the experiment's segments"}) from None


def queue(session: SessionDep, response: Response, *, kind: str, task: str, parameters: dict,
          owner_id: int, experiment_id: int | None = None) -> JobAccepted:
    """Store and publish a job; answer 202 with its URL in the body and ``Location``."""
    job = jobs_crud.submit(session, kind=kind, task_name=task, parameters=parameters,
                           experiment_id=experiment_id, owner_id=owner_id)
    url = f"/api/v1/jobs/{job.id}"
    response.headers["Location"] = url
    return JobAccepted(job=job_out(session, job), job_url=url)


def parameters_csv(parameters: list[dict], extra: dict[str, object] | None = None) -> str:
    extra = extra or {}
    header = (*extra, *PARAMETER_CSV_COLUMNS)
    return rows_to_csv(header, ([*extra.values(), *(p.get(c) for c in PARAMETER_CSV_COLUMNS)]
                                for p in parameters))


def csv_response(text: str, filename: str) -> Response:
    return Response(text, media_type="text/csv",
                    headers={"Content-Disposition": attachment(filename)})


@router.post(
    "/experiments/{experiment_id}/fits",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=JobAccepted,
    operation_id="create_fit",
)
def create_fit(session: SessionDep, user: StaffUser, experiment_id: ResourceId,
               request: FitRequest, response: Response) -> JobAccepted:
    """Queue a fit of a model to the experiment's K/K0 curve; poll the job URL for the result."""
    experiment = get_or_404(session, experiment_id)
    require_conditions(experiment, request.model, request.x_unit, "model")
    require_segment(experiment, request.segment)
    return queue(session, response, kind="fit", task="worker.tasks.run_fit",
                 parameters=request.model_dump(mode="json"), owner_id=user.id,
                 experiment_id=experiment.id)


@router.get("/experiments/{experiment_id}/fits", response_model=list[FitOut],
            operation_id="list_experiment_fits")
def list_fits(session: SessionDep, _user: CurrentUser, experiment_id: ResourceId) -> list[FitOut]:
    experiment = get_or_404(session, experiment_id)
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
        text = parameters_csv(fit.report["parameters"],
                              {"fit_id": fit.id, "experiment_id": fit.experiment_id,
                               "model": fit.model})
        return csv_response(text, f"fit-{fit.id}.csv")
    return FitOut.model_validate(fit)

