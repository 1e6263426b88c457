"""Celery worker: tasks and the numerics they run (worker/models, worker/sph)."""
