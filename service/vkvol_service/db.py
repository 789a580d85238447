"""The service's state, in its database: jobs and their tasks (SQLAlchemy 2). SQLite in WAL mode
by default (one machine: the API and its in-process workers share the file); PostgreSQL by URL
when workers run on many machines. Times are seconds since the epoch (floats), so that a lease
compares the same way in both."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from sqlalchemy import (
    JSON,
    Connection,
    Engine,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    UniqueConstraint,
    create_engine,
    event,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

__all__ = ["Base", "JobRow", "RenderRow", "TaskRow", "alembic_config", "open_database"]

# How long a writer waits for SQLite's lock before it gives up: the API and the workers take
# turns, each write being short.
SQLITE_BUSY_TIMEOUT_MS = 10_000


class Base(DeclarativeBase):
    pass


class JobRow(Base):
    __tablename__ = "jobs"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    idempotency_key: Mapped[str | None] = mapped_column(String(200), unique=True)
    request_hash: Mapped[str] = mapped_column(String(64))  # of the submission, for its key
    state: Mapped[str] = mapped_column(String(20), index=True)
    priority: Mapped[int] = mapped_column(Integer, default=0)
    spec: Mapped[dict[str, Any]] = mapped_column(JSON)
    error: Mapped[str | None] = mapped_column(Text)
    # The whole job's artifacts once it completed: {"report": "SHA.json", "flipbook": "SHA.png"}.
    artifacts: Mapped[dict[str, str] | None] = mapped_column(JSON)
    created_at: Mapped[float] = mapped_column(Float)
    updated_at: Mapped[float] = mapped_column(Float)
    tasks: Mapped[list[TaskRow]] = relationship(
        back_populates="job", order_by="TaskRow.index", cascade="all, delete-orphan"
    )


class TaskRow(Base):
    __tablename__ = "tasks"
    __table_args__ = (UniqueConstraint("job_id", "index"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id"), index=True)
    index: Mapped[int] = mapped_column(Integer)  # its place in the job
    state: Mapped[str] = mapped_column(String(20), index=True)
    spec: Mapped[dict[str, Any]] = mapped_column(JSON)  # what it renders
    # Each claim is the next attempt; a write that names an older one is from a worker whose
    # lease was taken from it, and is refused (a fence against late writers).
    attempt: Mapped[int] = mapped_column(Integer, default=0)
    # The attempt its job was last retried at: its tries since are `attempt - retry_base`.
    retry_base: Mapped[int] = mapped_column(Integer, default=0)
    lease_owner: Mapped[str | None] = mapped_column(String(200))
    lease_expires: Mapped[float | None] = mapped_column(Float)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    # A task queued again after an infrastructure fault waits until then (the retry's backoff).
    not_before: Mapped[float | None] = mapped_column(Float)
    # When it was last announced to the workers through the queue (the Redis mode): a queued
    # task whose message was lost is announced again.
    dispatched_at: Mapped[float | None] = mapped_column(Float)
    started_at: Mapped[float | None] = mapped_column(Float)  # of its latest attempt
    finished_at: Mapped[float | None] = mapped_column(Float)
    # What ended it, when it did not complete: "scene", "runner", "timeout", "crash", "killed",
    # "memory", "lease", "canceled" (the metrics count failures by it).
    fault: Mapped[str | None] = mapped_column(String(20))
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[float] = mapped_column(Float)
    updated_at: Mapped[float] = mapped_column(Float, index=True)  # the live routes watch it
    job: Mapped[JobRow] = relationship(back_populates="tasks")


class RenderRow(Base):
    """A render already made, by the content key of everything its images depend on (the job
    as the runner reads it, every file named by content, the runner binary and the device):
    a task with the same key is not rendered again."""

    __tablename__ = "renders"

    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    result: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[float] = mapped_column(Float)


def _sqlite_pragmas(connection: Any, _record: Any) -> None:
    cursor = connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA synchronous=FULL")  # a job acknowledged is on disk, power cut or not
    cursor.close()


MIGRATIONS = Path(__file__).parent / "migrations"


def alembic_config(connection: Connection | None = None) -> Config:
    """Alembic's configuration for the service's migrations (`migrations/versions`)."""
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    config.attributes["connection"] = connection
    return config


def open_database(url: str) -> Engine:
    """An engine for `url` (`sqlite:///PATH` or `postgresql+psycopg://...`), the database
    brought to the newest migration (Alembic), so that one schema serves every process."""
    engine = create_engine(url, pool_pre_ping=True)
    if engine.dialect.name == "sqlite":
        event.listen(engine, "connect", _sqlite_pragmas)
    with engine.begin() as connection:
        command.upgrade(alembic_config(connection), "head")
    return engine
