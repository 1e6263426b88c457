"""A job's life on a worker: claim, heartbeat, progress, cancellation, finish, retries.

The job row is the source of truth. A delivery first *claims* the row with one conditional
UPDATE: it runs only if the job is queued, or running with a heartbeat older than
``job_stale_after_s`` (its worker died). The claim stores a fresh token; the heartbeat
thread renews ``heartbeat_at`` only while the token is still its own, so if a stale job was
given to another worker, the first delivery notices at its next heartbeat and stops without
touching the row (never two deliveries at once).
"""

from __future__ import annotations

import logging
import threading
import traceback
import uuid
from collections.abc import Callable
from datetime import timedelta

from sqlalchemy import or_, select, update
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session

from backend.db.session import session_factory
from backend.db.tables import Job, JobStatus, utcnow
from backend.settings import Settings, get_settings
from worker.provenance import provenance

log = logging.getLogger(__name__)

TRANSIENT_ERRORS = (OperationalError, ConnectionError, TimeoutError)


class JobCancelled(Exception):
    """Raised inside a task when the job's row says it was cancelled."""


class JobLost(Exception):
    """Raised inside a task whose claim was taken over by another delivery."""


class Heartbeat:
    """A daemon thread that renews the claimed job's heartbeat and watches for a cancel.

    It uses its own database session (sessions are not thread-safe); the task body reads
    ``cancel_requested`` and ``lost`` without a database round trip.
    """

    def __init__(self, settings: Settings, job_id: int, token: str) -> None:
        self.settings, self.job_id, self.token = settings, job_id, token
        self.cancel_requested = False
        self.lost = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name=f"heartbeat-{job_id}",
                                        daemon=True)

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=10)

    def beat(self) -> None:
        with session_factory(self.settings)() as session:
            renewed = session.execute(
                update(Job).where(Job.id == self.job_id, Job.claim_token == self.token)
                .values(heartbeat_at=utcnow())).rowcount
            cancel = session.scalar(select(Job.cancel_requested).where(Job.id == self.job_id))
            session.commit()
        self.lost = self.lost or renewed == 0
        self.cancel_requested = bool(cancel)

    def _loop(self) -> None:
        while not self._stop.wait(self.settings.job_heartbeat_s):
            try:
                self.beat()
            except Exception:  # a database hiccup: the next beat tries again
                log.warning("heartbeat of job %s failed", self.job_id, exc_info=True)


class JobContext:
    """A running job's handle on its row: progress, heartbeat, cancellation checks."""

    def __init__(self, session: Session, job: Job, settings: Settings,
                 heartbeat: Heartbeat | None = None) -> None:
        self.session = session
        self.job = job
        self.settings = settings
        self.heartbeat = heartbeat

    def check(self, cancel: bool = True) -> None:
        """Raise if the job was taken over (or cancelled) as last seen by the heartbeat."""
        if self.heartbeat is not None and self.heartbeat.lost:
            raise JobLost()
        if cancel and self.heartbeat is not None and self.heartbeat.cancel_requested:
            raise JobCancelled()

    def progress(self, fraction: float, message: str) -> None:
        self.session.refresh(self.job, ["cancel_requested", "claim_token"])
        if self.heartbeat is not None and self.job.claim_token != self.heartbeat.token:
            raise JobLost()
        if self.job.cancel_requested:
            raise JobCancelled()
        self.job.progress = float(min(max(fraction, 0.0), 1.0))
        self.job.progress_message = message[:500]
        self.job.heartbeat_at = utcnow()
        self.session.commit()


def claim(session: Session, settings: Settings, job_id: int, node: str | None) -> str | None:
    """Take the job for this delivery; the claim token, or None if it is not ours to run."""
    token = uuid.uuid4().hex
    now = utcnow()
    stale = now - timedelta(seconds=settings.job_stale_after_s)
    claimed = session.execute(
        update(Job).where(
            Job.id == job_id,
            or_(Job.status == JobStatus.queued.value,
                (Job.status == JobStatus.running.value)
                & or_(Job.heartbeat_at.is_(None), Job.heartbeat_at < stale)))
        .values(status=JobStatus.running.value, claim_token=token, heartbeat_at=now,
                deliveries=Job.deliveries + 1, worker_hostname=node)
    ).rowcount
    session.commit()
    return token if claimed == 1 else None


def run_job(job_id: int, body: Callable[[JobContext], None], *, node: str | None = None,
            settings: Settings | None = None) -> None:
    """Claim, run and finish a job row around ``body``; never leaves it ``running``."""
    settings = settings or get_settings()
    with session_factory(settings)() as session:
        job = session.get(Job, job_id)
        if job is None:
            log.warning("job %s not found; dropping its message", job_id)
            return
        if JobStatus(job.status).is_final:
            log.info("job %s is already %s; nothing to do", job_id, job.status)
            return
        token = claim(session, settings, job_id, node)
        if token is None:
            log.info("job %s is running elsewhere with a live heartbeat; dropping this "
                     "delivery", job_id)
            return
        session.refresh(job)
        if job.deliveries > settings.job_max_deliveries:
            finish(session, job, token, JobStatus.failed,
                   error=f"gave up after {job.deliveries - 1} deliveries "
                   f"(limit {settings.job_max_deliveries}); {last_progress(job)}")
            return
        resumed = job.started_at is not None
        job.started_at = job.started_at or utcnow()
        job.provenance = provenance()
        job.progress_message = "resumed" if resumed else "started"
        session.commit()
        with Heartbeat(settings, job_id, token) as heartbeat:
            context = JobContext(session, job, settings, heartbeat)
            _run_body(session, job, token, body, context)


def _run_body(session: Session, job: Job, token: str, body: Callable[[JobContext], None],
              context: JobContext) -> None:
    try:
        body(context)
    except JobLost:
        session.rollback()
        log.warning("job %s was taken over by another delivery; this one stops", job.id)
    except JobCancelled as exc:
        session.rollback()
        finish(session, job, token, JobStatus.cancelled,
               message=str(exc) or "cancelled while running")
    except TRANSIENT_ERRORS:
        session.rollback()
        _release_for_retry(job.id, token)
        raise  # retried by Celery with backoff
    except Exception as exc:  # a job must end with a reason (time limits included)
        session.rollback()
        summary = "".join(traceback.format_exception(exc, limit=-4))
        session.refresh(job)
        finish(session, job, token, JobStatus.failed,
               error=f"{type(exc).__name__}: {exc}\n{last_progress(job)}\n{summary}"[:20000])
    else:
        finish(session, job, token, JobStatus.succeeded, message="done")


def last_progress(job: Job) -> str:
    return f"last progress: {job.progress:.0%} ({job.progress_message})"


def finish(session: Session, job: Job, token: str, status: JobStatus, *,
           message: str | None = None, error: str | None = None) -> None:
    """Write the final status, unless another delivery has claimed the job meanwhile."""
    session.refresh(job, ["claim_token"])
    if job.claim_token != token:
        log.warning("job %s belongs to another delivery now; not finishing it", job.id)
        return
    job.status = status.value
    job.finished_at = utcnow()
    job.heartbeat_at = job.finished_at
    if status is JobStatus.succeeded:
        job.progress = 1.0
    if message:
        job.progress_message = message
    job.error = error
    session.commit()


def _release_for_retry(job_id: int, token: str) -> None:
    """Put the job back to queued so that Celery's retry can claim it at once."""
    try:
        with session_factory()() as session:
            session.execute(update(Job).where(Job.id == job_id, Job.claim_token == token)
                            .values(status=JobStatus.queued.value, claim_token=None))
            session.commit()
    except TRANSIENT_ERRORS:  # the database is down: the watchdog requeues it once stale
        log.warning("could not release job %s for its retry", job_id)


def retrying(task, job_id: int, body: Callable[[JobContext], None]) -> None:  # noqa: ANN001
    """Run a job, retrying transient failures with exponential backoff up to the task's cap."""
    try:
        run_job(job_id, body, node=getattr(task.request, "hostname", None))
    except TRANSIENT_ERRORS as exc:
        if task.request.retries >= task.max_retries:
            _fail_after_retries(job_id, exc)
            return
        raise task.retry(exc=exc, countdown=min(60, 2 ** task.request.retries)) from exc


def _fail_after_retries(job_id: int, exc: Exception) -> None:
    try:
        with session_factory()() as session:
            job = session.get(Job, job_id)
            if job is not None and not JobStatus(job.status).is_final:
                job.status = JobStatus.failed.value
                job.finished_at = utcnow()
                job.error = f"transient error persisted after retries: {exc}; " \
                            f"{last_progress(job)}"
                session.commit()
    except TRANSIENT_ERRORS:
        log.exception("could not mark job %s failed", job_id)
