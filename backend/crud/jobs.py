"""Jobs: create and queue, cancel, read. The database row is the job's source of truth."""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend import queue
from backend.crud import quotas
from backend.db.tables import Job, JobStatus, utcnow
from backend.settings import Settings, get_settings


class BrokerUnavailable(RuntimeError):
    """The task could not be handed to the broker; the job row has been removed again."""


def submit(session: Session, *, kind: str, task_name: str, parameters: dict[str, Any],
           experiment_id: int | None = None, owner_id: int | None = None,
           settings: Settings | None = None) -> Job:
    """Store a queued job, then publish its id; if publishing fails, leave no orphan job.

    :class:`~backend.crud.quotas.QuotaExceeded` when the owner has too many jobs queued or
    running."""
    quotas.check_jobs(session, settings or get_settings(), owner_id)
    job = new_job(session, kind=kind, task_name=task_name, parameters=parameters,
                  experiment_id=experiment_id, owner_id=owner_id)
    session.commit()
    publish_or_remove(session, [job], [job])
    return job


def new_job(session: Session, *, kind: str, task_name: str, parameters: dict[str, Any],
            experiment_id: int | None = None, owner_id: int | None = None,
            task_options: dict[str, Any] | None = None) -> Job:
    """Add a queued job row (flushed, not committed); publish it with :func:`publish_or_remove`."""
    job = Job(kind=kind, status=JobStatus.queued.value, parameters=parameters,
              experiment_id=experiment_id, owner_id=owner_id, progress_message="queued",
              task_name=task_name, task_options=task_options or {})
    session.add(job)
    session.flush()
    return job


def publish(job: Job) -> str:
    """Hand a committed job to the broker; returns the Celery task id."""
    return queue.publish(job.task_name, job.id, job.task_options)


def publish_or_remove(session: Session, jobs: list[Job], rows: list[Any]) -> None:
    """Publish committed jobs; if the broker fails, delete ``rows`` (jobs and what belongs
    to them, parents last) so that nothing is half-stored, and raise :class:`BrokerUnavailable`.

    A job published before the failure finds its row gone and is dropped by the worker.
    """
    try:
        for job in jobs:
            job.celery_task_id = publish(job)
    except Exception as exc:  # kombu raises several types for an unreachable broker
        session.rollback()
        for row in rows:
            session.delete(row)
        session.commit()
        raise BrokerUnavailable(f"the job queue (broker) is unavailable: {exc}") from exc
    session.commit()


def request_cancel(session: Session, job: Job) -> Job:
    """Cancel a queued job at once; ask a running one to stop at its next check."""
    if job.status == JobStatus.queued.value:
        job.status = JobStatus.cancelled.value
        job.finished_at = utcnow()
        job.progress_message = "cancelled before it started"
    job.cancel_requested = True
    session.commit()
    return job


def list_jobs(session: Session, *, limit: int, offset: int, status: str | None = None,
              kind: str | None = None, experiment_id: int | None = None) -> tuple[list[Job], int]:
    query = select(Job)
    if status:
        query = query.where(Job.status == status)
    if kind:
        query = query.where(Job.kind == kind)
    if experiment_id is not None:
        query = query.where(Job.experiment_id == experiment_id)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = session.scalars(query.order_by(Job.id.desc()).limit(limit).offset(offset)).all()
    return list(rows), total
