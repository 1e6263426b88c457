"""The Celery application, configured for long jobs.

Late acknowledgement with prefetch 1 means a job whose worker dies is redelivered, not
lost; the visibility timeout is longer than the longest job so Redis does not redeliver a
job that is still running. Messages carry job ids only: the database holds the rest.
"""

from __future__ import annotations

from celery import Celery

from backend.settings import Settings, get_settings


def broker_transport_options(settings: Settings) -> dict:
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


def make_celery(settings: Settings) -> Celery:
    app = Celery("slimtube", broker=settings.celery_broker_url, include=["worker.tasks"])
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


celery_app = make_celery(get_settings())
