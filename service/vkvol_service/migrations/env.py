"""Alembic's environment for the service's database: run by `db.open_database` (every process
that opens the database brings it to the newest revision first) with the connection it made.
On PostgreSQL an advisory lock makes the API and workers that start together migrate one at a
time."""

from __future__ import annotations

from alembic import context
from sqlalchemy import text

from vkvol_service.db import Base

# Any number that no other user of the database takes as its advisory lock.
MIGRATION_LOCK = 0x766B766F6C

connection = context.config.attributes["connection"]
context.configure(
    connection=connection,
    target_metadata=Base.metadata,
    render_as_batch=connection.dialect.name == "sqlite",  # SQLite alters tables by copying
)
with context.begin_transaction():
    if connection.dialect.name == "postgresql":
        connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": MIGRATION_LOCK})
    context.run_migrations()
