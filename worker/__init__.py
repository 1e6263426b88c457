"""Celery worker side of the service, and the numerics it runs (``worker.models``, ``worker.sph``).
"""
