"""Joint fits: one model fitted to several experiments that share some parameters."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Response, status
from sqlalchemy import func, select

from backend import queue
from backend.api.csv_export import csv_response, parameters_csv
from backend.api.deps import CurrentUser, SessionDep, StaffUser
from backend.api.lookups import experiment_or_404
from backend.api.schemas.common import MAX_ID, Page, ResourceId
from backend.api.schemas.fits import JointFitOut
from backend.api.schemas.jobs import JobAccepted
from backend.api.submission import accept_job, require_conditions, require_segment
from backend.crud import reports
from backend.db.tables import JointFit
from backend.specs.fits import JointFitRequest

router = APIRouter(prefix="/joint-fits", tags=["joint fits"])


@router.post("", status_code=status.HTTP_202_ACCEPTED, response_model=JobAccepted,
             operation_id="create_joint_fit")
def create_joint_fit(session: SessionDep, user: StaffUser, request: JointFitRequest,
                     response: Response) -> JobAccepted:
    """Queue a joint fit (e.g. runs at different rates on the same oil sharing K_fin/K_init)."""
    for i, experiment_id in enumerate(request.experiment_ids):
        if not 1 <= experiment_id <= MAX_ID:
            raise HTTPException(422, {"message": f"experiment_ids[{i}]: {experiment_id} is not "
                                      "an experiment id", "field": f"experiment_ids[{i}]"})
        experiment = experiment_or_404(session, experiment_id)
        require_conditions(experiment, request.model, request.x_unit, f"experiment_ids[{i}]")
        require_segment(experiment, request.segment)
    return accept_job(session, response, kind="joint_fit", task=queue.TASK_JOINT_FIT,
                 parameters=request.model_dump(mode="json"), owner_id=user.id)


@router.get("", response_model=Page[JointFitOut], operation_id="list_joint_fits")
def list_joint_fits(session: SessionDep, _user: CurrentUser,
                    limit: Annotated[int, Query(ge=1, le=200)] = 50,
                    offset: Annotated[int, Query(ge=0, le=MAX_ID)] = 0) -> Page[JointFitOut]:
    rows = session.scalars(select(JointFit).order_by(JointFit.id.desc())
                           .limit(limit).offset(offset)).all()
    total = session.scalar(select(func.count()).select_from(JointFit)) or 0
    return Page(items=[JointFitOut.model_validate(r) for r in rows], total=total, limit=limit,
                offset=offset)


@router.get("/{joint_fit_id}", response_model=JointFitOut, operation_id="get_joint_fit",
            responses={200: {"content": {"text/csv": {}},
                             "description": "JSON report, or parameters per experiment as CSV"}})
def get_joint_fit(session: SessionDep, _user: CurrentUser, joint_fit_id: ResourceId,
                  format: Annotated[Literal["json", "csv"], Query()] = "json"
                  ) -> JointFitOut | Response:
    joint = session.get(JointFit, joint_fit_id)
    if joint is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"joint fit {joint_fit_id} not found")
    if format == "csv":
        parts = [parameters_csv(parameters, {"dataset": label})
                 for label, parameters in reports.dataset_parameters(joint.report)]
        text = parts[0] + "".join(p.split("\n", 1)[1] for p in parts[1:]) if parts else ""
        return csv_response(text, f"joint-fit-{joint.id}.csv")
    return JointFitOut.model_validate(joint)
