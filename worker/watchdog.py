"""Worker start-up hooks and the watchdog that requeues jobs whose worker has died.

A job whose worker was killed (SIGKILL, a machine restart) stays ``running`` with a heartbeat
that no longer moves. Every worker runs a watchdog thread that looks for such jobs and, with
one conditional UPDATE per job (so two watchdogs never requeue the same job twice), puts them
back to ``queued`` and publishes them again. The next delivery claims the job, and a run
resumes from its last checkpoint. A job already delivered ``job_max_deliveries`` times is
marked failed with the reason instead.
"""

from __future__ import annotations

import logging
import tempfile
import threading
from datetime import timedelta

from celery.signals import worker_process_init, worker_ready, worker_shutdown
from sqlalchemy import select, update
from sqlalchemy.orm import Session

from backend.crud import calibrations as calibrations_crud
from backend.crud import jobs as jobs_crud
from backend.db.session import engine_for, make_engine
from backend.db.tables import Job, JobStatus, utcnow
from backend.settings import Settings, get_settings
from worker.job_lifecycle import last_progress

log = logging.getLogger(__name__)


def requeue_stale_jobs(session: Session, settings: Settings) -> list[int]:
    """Requeue (or fail, past the delivery cap) running jobs with a stale heartbeat."""
    cutoff = utcnow() - timedelta(seconds=settings.job_stale_after_s)
    stale = session.scalars(select(Job).where(
        Job.status == JobStatus.running.value,
        (Job.heartbeat_at < cutoff) | Job.heartbeat_at.is_(None))).all()
    requeued = []
    for job in stale:
        silent_since = job.heartbeat_at.isoformat() if job.heartbeat_at else "its start"
        condition = (Job.id == job.id, Job.status == JobStatus.running.value,
                     Job.heartbeat_at == job.heartbeat_at if job.heartbeat_at is not None
                     else Job.heartbeat_at.is_(None))
        if job.deliveries >= settings.job_max_deliveries or not job.task_name:
            done = session.execute(update(Job).where(*condition).values(
                status=JobStatus.failed.value, finished_at=utcnow(), claim_token=None,
                error=f"worker {job.worker_hostname} stopped heartbeating (last beat "
                f"{silent_since}) after {job.deliveries} deliveries (limit "
                f"{settings.job_max_deliveries}); {last_progress(job)}")).rowcount
            session.commit()
            if done:
                log.warning("job %s failed: worker lost too often", job.id)
            continue
        done = session.execute(update(Job).where(*condition).values(
            status=JobStatus.queued.value, claim_token=None,
            progress_message=f"requeued: worker {job.worker_hostname} silent since "
            f"{silent_since}")).rowcount
        session.commit()
        if done:
            session.refresh(job)
            job.celery_task_id = jobs_crud.publish(job)
            session.commit()
            requeued.append(job.id)
            log.warning("job %s requeued: its worker stopped heartbeating", job.id)
    return requeued


class Watchdog:
    """A daemon thread running :func:`requeue_stale_jobs` every few seconds."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        # Its own engine without a pool: nothing is inherited by forked pool processes.
        self.engine = make_engine(settings.sqlalchemy_url, pooled=False)
        self.interval = min(30.0, max(1.0, settings.job_stale_after_s / 3))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="job-watchdog", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                with Session(self.engine) as session:
                    requeue_stale_jobs(session, self.settings)
                with Session(self.engine) as session:
                    # a calibration whose run ended while no worker advanced it (lost event)
                    calibrations_crud.advance_all(session, self.settings)
            except Exception:  # the database or broker is down: try again next round
                log.warning("watchdog round failed", exc_info=True)
            self._stop.wait(self.interval)


_watchdog: Watchdog | None = None


@worker_ready.connect
def _start_watchdog(**_: object) -> None:
    global _watchdog
    _watchdog = Watchdog(get_settings())
    _watchdog.start()


@worker_shutdown.connect
def _stop_watchdog(**_: object) -> None:
    if _watchdog is not None:
        _watchdog.stop()


@worker_process_init.connect
def _fresh_process(**_: object) -> None:
    """In each forked pool process: a new engine, and the SPH kernels loaded in the
    background (from numba's cache) so that a run does not pay for it."""
    engine_for.cache_clear()
    threading.Thread(target=_warm_up_solver, name="sph-warm-up", daemon=True).start()


def _warm_up_solver() -> None:
    from worker.sph.simulation import run

    try:
        with tempfile.TemporaryDirectory() as folder:
            run({"geometry": "channel", "channel_width": 4e-5, "channel_length": 4e-5,
                 "dx": 4e-6, "t_end": 2e-6, "snapshot_times": [0.0]}, folder)
    except Exception:  # noqa: BLE001 - a warm-up failure must not stop the worker
        log.warning("SPH warm-up failed", exc_info=True)
