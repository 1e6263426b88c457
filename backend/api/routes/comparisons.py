"""Model comparisons: several models fitted to one experiment, ranked by AIC, in one job."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Response, status
from sqlalchemy import select

from backend import queue
from backend.api.csv_export import csv_response, rows_to_csv
from backend.api.deps import CurrentUser, SessionDep, StaffUser
from backend.api.lookups import experiment_or_404
from backend.api.schemas.common import ResourceId
from backend.api.schemas.fits import ComparisonOut
from backend.api.schemas.jobs import JobAccepted
from backend.api.submission import accept_job, require_conditions, require_segment
from backend.crud import reports
from backend.db.tables import ModelComparison
from backend.specs.fits import ComparisonRequest

router = APIRouter(tags=["comparisons"])

RANKING_CSV_COLUMNS = ("rank", "label", "model", "status", "aic", "aicc", "bic", "delta_aic",
                       "akaike_weight", "rmse", "n_free", "message")


@router.post("/experiments/{experiment_id}/comparisons", status_code=status.HTTP_202_ACCEPTED,
             response_model=JobAccepted, operation_id="create_comparison")
def create_comparison(session: SessionDep, user: StaffUser, experiment_id: ResourceId,
                      request: ComparisonRequest, response: Response) -> JobAccepted:
    """Queue a comparison: every listed model fitted to the same curve, ranked by AIC."""
    experiment = experiment_or_404(session, experiment_id)
    for i, spec in enumerate(request.specs):
        require_conditions(experiment, spec.model, request.x_unit, f"models[{i}]")
    require_segment(experiment, request.segment)
    return accept_job(session, response, kind="comparison", task=queue.TASK_COMPARISON,
                 parameters=request.model_dump(mode="json"), owner_id=user.id,
                 experiment_id=experiment.id)


@router.get("/experiments/{experiment_id}/comparisons", response_model=list[ComparisonOut],
            operation_id="list_experiment_comparisons")
def list_comparisons(session: SessionDep, _user: CurrentUser,
                     experiment_id: ResourceId) -> list[ComparisonOut]:
    experiment = experiment_or_404(session, experiment_id)
    rows = session.scalars(select(ModelComparison)
                           .where(ModelComparison.experiment_id == experiment.id)
                           .order_by(ModelComparison.id)).all()
    return [ComparisonOut.model_validate(r) for r in rows]


@router.get("/comparisons/{comparison_id}", response_model=ComparisonOut,
            operation_id="get_comparison",
            responses={200: {"content": {"text/csv": {}},
                             "description": "JSON report, or the ranking table as CSV"}})
def get_comparison(session: SessionDep, _user: CurrentUser, comparison_id: ResourceId,
                   format: Annotated[Literal["json", "csv"], Query()] = "json"
                   ) -> ComparisonOut | Response:
    comparison = session.get(ModelComparison, comparison_id)
    if comparison is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"comparison {comparison_id} not found")
    if format == "csv":
        rows = reports.ranking_rows(comparison.report)
        text = rows_to_csv(RANKING_CSV_COLUMNS,
                           ([r.get(c) for c in RANKING_CSV_COLUMNS] for r in rows))
        return csv_response(text, f"comparison-{comparison.id}.csv")
    return ComparisonOut.model_validate(comparison)
