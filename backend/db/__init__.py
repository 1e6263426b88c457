"""Database layer: SQLAlchemy 2 tables (ORM classes), engine and session, array storage."""
