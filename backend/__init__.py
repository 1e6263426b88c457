"""Slim-tube asphaltene service: FastAPI app, database, log ingestion."""
