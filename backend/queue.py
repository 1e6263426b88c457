"""The job queue as the backend sees it: the Celery configuration, the task names, publishing.

The backend hands work to the workers by task *name* with a job id; it never imports the
worker package. Late acknowledgement with prefetch 1 means a job whose worker dies is
redelivered, not lost; the visibility timeout is longer than the longest job so Redis does
not redeliver a job that is still running. Messages carry job ids only: the database holds
the rest. The worker builds its own app from :func:`make_celery` (``worker/celery_app.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from celery import Celery

from backend.settings import Settings, get_settings

TASK_FIT = "worker.tasks.run_fit"
TASK_COMPARISON = "worker.tasks.run_comparison"
TASK_JOINT_FIT = "worker.tasks.run_joint_fit"
TASK_SIMULATION = "worker.tasks.run_simulation"

#: retries of one publish before the job counts as not queued
_PUBLISH_RETRY = {"max_retries": 2, "interval_start": 0.0, "interval_step": 0.3}


def broker_transport_options(settings: Settings) -> dict[str, Any]:
    """Transport options: folders of the embedded filesystem broker, or Redis's timeout."""
    if settings.uses_filesystem_broker:
        folder = settings.broker_folder
        for sub in ("queue", "processed", "control"):
            (folder / sub).mkdir(parents=True, exist_ok=True)
        return {
            "data_folder_in": str(folder / "queue"),
            "data_folder_out": str(folder / "queue"),
            "processed_folder": str(folder / "processed"),
            "control_folder": str(folder / "control"),  # default: ./control in the cwd
            "store_processed": False,
            "polling_interval": 0.1,
        }
    return {"visibility_timeout": settings.job_visibility_timeout_s}


def make_celery(settings: Settings, include: Sequence[str] = ()) -> Celery:
    """A Celery app on ``settings``' broker and queue (``include``: the worker's task modules)."""
    app = Celery("slimtube", broker=settings.celery_broker_url, include=list(include))
    app.conf.update(
        broker_transport_options=broker_transport_options(settings),
        broker_connection_retry_on_startup=True,
        broker_connection_timeout=3.0,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        task_ignore_result=True,
        task_serializer="json",
        accept_content=["json"],
        task_default_queue=settings.celery_queue,
        worker_hijack_root_logger=False,
        worker_send_task_events=False,
        timezone="UTC",
    )
    return app


_client: Celery | None = None


def client() -> Celery:
    """The publishing app for the process's settings, made on first use (the broker is only
    needed when submitting)."""
    global _client
    if _client is None:
        _client = make_celery(get_settings())
    return _client


def publish(task_name: str, job_id: int, options: dict[str, Any] | None = None) -> str:
    """Hand a committed job to the broker by task name; returns the Celery task id."""
    result = client().send_task(task_name, args=[job_id], **(options or {}), retry=True,
                                retry_policy=_PUBLISH_RETRY)
    return result.id


def check_broker(timeout_s: float = 2.0) -> None:
    """Raise if the broker cannot be reached (for the health check)."""
    with client().connection_for_write() as conn:
        conn.ensure_connection(max_retries=1, timeout=timeout_s)
