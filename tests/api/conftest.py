"""Fixtures for API tests."""

from __future__ import annotations

import pytest


@pytest.fixture
def idle_queue(settings, monkeypatch) -> None:
    """Send tasks to a queue that no worker consumes, so queued jobs stay queued."""
    import worker.celery_app as celery_module

    unconsumed = settings.model_copy(update={"celery_queue": f"{settings.celery_queue}-idle"})
    monkeypatch.setattr(celery_module, "celery_app", celery_module.make_celery(unconsumed))


