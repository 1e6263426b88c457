"""The worker's Celery application: the backend's queue configuration plus the task module.

Started by ``celery -A worker.celery_app worker`` (the launcher, docker-compose, the tests).
"""

from __future__ import annotations

from backend.queue import make_celery
from backend.settings import get_settings

celery_app = make_celery(get_settings(), include=["worker.tasks"])
