"""Celery tasks: the one place where numerics meet the database.

Each task loads its inputs by job id, runs pure code from ``worker.models`` (later
``worker.sph``), and writes status, progress, results and provenance back to the job row.
"""

from __future__ import annotations

import logging
import socket
import traceback
from collections.abc import Callable

import numpy as np
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session

from backend.api.schemas.fits import ComparisonRequest, FitRequest, JointFitRequest
from backend.crud import experiments as experiments_crud
from backend.db import series_store
from backend.db.models import (Experiment, FitResult, Job, JobStatus, JointFit, ModelComparison,
                               utcnow)
from backend.db.session import session_factory
from backend.settings import get_settings
from worker.celery_app import celery_app
from worker.models import compare_models, fit_joint, fit_model
from worker.provenance import provenance

log = logging.getLogger(__name__)

TRANSIENT_ERRORS = (OperationalError, ConnectionError, TimeoutError)


class JobCancelled(Exception):
    """Raised inside a task when the job's row says it was cancelled."""


class JobContext:
    """A running job's handle on its row: progress, heartbeat, cancellation checks."""

    def __init__(self, session: Session, job: Job) -> None:
        self.session = session
        self.job = job

    def progress(self, fraction: float, message: str) -> None:
        self.session.refresh(self.job, ["cancel_requested"])
        if self.job.cancel_requested:
            raise JobCancelled()
        self.job.progress = float(min(max(fraction, 0.0), 1.0))
        self.job.progress_message = message[:500]
        self.job.heartbeat_at = utcnow()
        self.session.commit()


def run_job(job_id: int, body: Callable[[JobContext], None]) -> None:
    """Start, run and finish a job row around ``body``; never leaves it ``running``."""
    settings = get_settings()
    with session_factory(settings)() as session:
        job = session.get(Job, job_id)
        if job is None:
            log.warning("job %s not found; dropping its message", job_id)
            return
        if JobStatus(job.status).is_final:
            log.info("job %s is already %s; nothing to do", job_id, job.status)
            return
        job.deliveries += 1
        if job.deliveries > settings.job_max_deliveries:
            _finish(session, job, JobStatus.failed,
                    error=f"gave up after {job.deliveries - 1} deliveries "
                    f"(limit {settings.job_max_deliveries}); last progress: "
                    f"{job.progress:.0%} {job.progress_message}")
            return
        job.status = JobStatus.running.value
        job.started_at = job.started_at or utcnow()
        job.heartbeat_at = utcnow()
        job.worker_hostname = socket.gethostname()
        job.provenance = provenance()
        job.progress_message = "started"
        session.commit()
        context = JobContext(session, job)
        try:
            body(context)
        except JobCancelled:
            session.rollback()
            _finish(session, job, JobStatus.cancelled, message="cancelled while running")
        except TRANSIENT_ERRORS:
            session.rollback()
            raise  # retried by Celery with backoff
        except Exception as exc:  # a job must end with a reason, never silently
            session.rollback()
            summary = "".join(traceback.format_exception(exc, limit=-4))
            _finish(session, job, JobStatus.failed,
                    error=f"{type(exc).__name__}: {exc}\n{summary}"[:20000])
        else:
            _finish(session, job, JobStatus.succeeded, message="done")


def _finish(session: Session, job: Job, status: JobStatus, *, message: str | None = None,
            error: str | None = None) -> None:
    job.status = status.value
    job.finished_at = utcnow()
    job.heartbeat_at = job.finished_at
    if status is JobStatus.succeeded:
        job.progress = 1.0
    if message:
        job.progress_message = message
    job.error = error
    session.commit()


def retrying(task, job_id: int, body: Callable[[JobContext], None]) -> None:  # noqa: ANN001
    """Run a job, retrying transient failures with exponential backoff up to the task's cap."""
    try:
        run_job(job_id, body)
    except TRANSIENT_ERRORS as exc:
        if task.request.retries >= task.max_retries:
            _fail_after_retries(job_id, exc)
            return
        raise task.retry(exc=exc, countdown=min(60, 2 ** task.request.retries)) from exc


def _fail_after_retries(job_id: int, exc: Exception) -> None:
    try:
        with session_factory()() as session:
            job = session.get(Job, job_id)
            if job is not None:
                _finish(session, job, JobStatus.failed,
                        error=f"transient error persisted after retries: {exc}")
    except TRANSIENT_ERRORS:
        log.exception("could not mark job %s failed", job_id)


@celery_app.task(name="worker.tasks.run_fit", bind=True, max_retries=5)
def run_fit(self, job_id: int) -> None:  # noqa: ANN001
    """Fit a permeability model to one experiment's K/K0 curve and store the report."""
    retrying(self, job_id, _fit_body)


@celery_app.task(name="worker.tasks.run_comparison", bind=True, max_retries=5)
def run_comparison(self, job_id: int) -> None:  # noqa: ANN001
    """Fit several models to one experiment and rank them by AIC."""
    retrying(self, job_id, _comparison_body)


@celery_app.task(name="worker.tasks.run_joint_fit", bind=True, max_retries=5)
def run_joint_fit(self, job_id: int) -> None:  # noqa: ANN001
    """Fit one model to several experiments with shared parameters."""
    retrying(self, job_id, _joint_fit_body)


class Curve:
    """One experiment's K/K0 curve as a fit sees it: usable points, conditions, T."""

    def __init__(self, session: Session, experiment_id: int, x_variable: str) -> None:
        experiment = session.get(Experiment, experiment_id)
        if experiment is None:
            raise LookupError(f"experiment {experiment_id} no longer exists")
        series = series_store.load(session, experiment.id, ["time_s", "pvi", "k_over_k0"])
        x = series["time_s"] if x_variable == "time" else series["pvi"]
        y = series["k_over_k0"]
        usable = np.isfinite(x) & np.isfinite(y) & (y > 0)
        self.experiment = experiment
        self.x, self.y = x[usable], y[usable]
        self.excluded_points = int((~usable).sum())
        self.conditions = experiments_crud.conditions(experiment)
        self.transit_time = (experiment.summary_json.get("front_transit_time_s")
                             if x_variable == "time" else 1.0)


def _fit_body(ctx: JobContext) -> None:
    job, session = ctx.job, ctx.session
    request = FitRequest.model_validate(job.parameters)
    ctx.progress(0.05, "loading series")
    curve = Curve(session, job.experiment_id, request.x)
    ctx.progress(0.1, f"fitting {request.model} to {curve.x.size} points")
    result = fit_model(request.model, curve.x, curve.y, conditions=curve.conditions,
                       **request.fit_kwargs(curve.transit_time))
    report = result.to_dict()
    report["T_mode"] = request.T
    report["excluded_points"] = curve.excluded_points
    ctx.progress(0.95, "storing result")
    session.add(FitResult(
        job_id=job.id, experiment_id=curve.experiment.id, owner_id=job.owner_id,
        model=request.model, x_variable=request.x, success=bool(report["success"]),
        rmse=report.get("rmse"), aic=report.get("aic"), bic=report.get("bic"), report=report,
    ))
    session.commit()


def _comparison_body(ctx: JobContext) -> None:
    job, session = ctx.job, ctx.session
    request = ComparisonRequest.model_validate(job.parameters)
    ctx.progress(0.05, "loading series")
    curve = Curve(session, job.experiment_id, request.x)
    specs = [{"model": spec.model, "label": spec.label or spec.model,
              **spec.options(request.T, curve.transit_time)} for spec in request.specs]
    ctx.progress(0.1, f"fitting {len(specs)} models to {curve.x.size} points")
    result = compare_models(specs, curve.x, curve.y, conditions=curve.conditions,
                            **request.common())
    report = result.to_dict()
    report["T_mode"] = request.T
    report["excluded_points"] = curve.excluded_points
    ctx.progress(0.95, "storing result")
    session.add(ModelComparison(job_id=job.id, experiment_id=curve.experiment.id,
                                owner_id=job.owner_id, best_model=report.get("best"),
                                report=report))
    session.commit()


def _joint_fit_body(ctx: JobContext) -> None:
    job, session = ctx.job, ctx.session
    request = JointFitRequest.model_validate(job.parameters)
    ctx.progress(0.05, "loading series")
    curves = [Curve(session, eid, request.x) for eid in request.experiment_ids]
    # T differs between experiments; with x = pvi it is 1 PV for all, else it is fitted.
    options = request.options(request.T, 1.0 if request.x == "pvi" else None)
    datasets = [{"x": c.x, "y": c.y, "conditions": c.conditions,
                 "label": f"experiment {c.experiment.id}"} for c in curves]
    ctx.progress(0.1, f"fitting {request.model} to {len(curves)} experiments")
    result = fit_joint(request.model, datasets, request.shared, **options, **request.common())
    report = result.to_dict()
    report["T_mode"] = request.T
    ctx.progress(0.95, "storing result")
    session.add(JointFit(job_id=job.id, owner_id=job.owner_id, model=request.model,
                         experiment_ids=list(request.experiment_ids),
                         success=bool(report["success"]), report=report))
    session.commit()
