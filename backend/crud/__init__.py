"""Database operations per resource, shared by routers and tasks."""
