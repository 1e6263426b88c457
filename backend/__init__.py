"""Slim-tube web service backend: API, settings, database, and log ingestion."""
