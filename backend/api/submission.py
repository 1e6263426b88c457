"""Submitting work from a route: the checks made at submission, storing and publishing the
job, and the job's JSON (shared by every router that queues work)."""

from __future__ import annotations

from fastapi import HTTPException, Response
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.api.schemas.jobs import JobAccepted, JobOut
from backend.crud import experiments as experiments_crud
from backend.crud import jobs as jobs_crud
from backend.db.tables import Experiment, FitResult, Job, JobStatus, JointFit, ModelComparison, Simulation
from worker.models import missing_conditions

# Where each kind of job leaves its result.
RESULTS = {"fit": (FitResult, "fits"), "comparison": (ModelComparison, "comparisons"),
           "joint_fit": (JointFit, "joint-fits"), "simulation": (Simulation, "simulations")}


def job_out(session: Session, job: Job) -> JobOut:
    out = JobOut.model_validate(job)
    # A run's page exists from submission on; other results once the job has succeeded.
    if job.kind in RESULTS and (job.status == JobStatus.succeeded.value
                                or job.kind == "simulation"):
        table, collection = RESULTS[job.kind]
        result_id = session.scalar(select(table.id).where(table.job_id == job.id))
        if result_id is not None:
            out.result_url = f"/api/v1/{collection}/{result_id}"
    return out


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


def accept_job(session: Session, response: Response, *, kind: str, task: str, parameters: dict,
          owner_id: int, experiment_id: int | None = None) -> JobAccepted:
    """Store and publish a job; answer 202 with its URL in the body and ``Location``."""
    job = jobs_crud.submit(session, kind=kind, task_name=task, parameters=parameters,
                           experiment_id=experiment_id, owner_id=owner_id)
    url = f"/api/v1/jobs/{job.id}"
    response.headers["Location"] = url
    return JobAccepted(job=job_out(session, job), job_url=url)
