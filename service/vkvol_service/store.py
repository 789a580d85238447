"""Jobs and tasks in the database, changed only through these functions, each in one
transaction, each change of state checked against `states`:

- `submit` makes a job and its tasks, or returns the job an `Idempotency-Key` made before (the
  same key with a different submission is a conflict);
- `claim` gives a worker the next queued task (by job priority, then age, then place) with a
  lease and the next attempt number. It is a conditional update (`... WHERE state = 'queued'`),
  so two workers never claim one task, on SQLite or PostgreSQL alike;
- `heartbeat` extends a lease, and `finish` ends a task: both only for the attempt that holds
  the task, so a worker whose lease expired and was given to another cannot write late;
- `requeue_expired` puts tasks whose lease ran out back in the queue;
- `cancel` and `retry` act on a whole job.

A job's state follows its tasks' (`_settle`): active while any is claimed, completed when all
are, failed when one failed for good, canceled once no task of a cancel-requested job runs.

Every change is made under a lock, so that what a function read is still so when it writes (a
cancel racing the last task's finish must not be lost): on SQLite the transaction takes the
database's write lock at its start (`BEGIN IMMEDIATE`); on PostgreSQL the job's row is locked
(`SELECT ... FOR UPDATE`) before its tasks are read, always the job before its tasks."""

from __future__ import annotations

import contextlib
import hashlib
import json
import time
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Engine, or_, select, text, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from .db import JobRow, RenderRow, TaskRow
from .states import check

__all__ = [
    "MAX_ATTEMPTS",
    "Claim",
    "RetryWhileRunning",
    "IdempotencyConflict",
    "NotFound",
    "cancel",
    "cached_render",
    "claim",
    "finish",
    "record_render",
    "heartbeat",
    "mark_dispatched",
    "queued_tasks",
    "requeue_expired",
    "retry",
    "submit",
]


# A task's tries (claims since it was last queued by a retry of its job) end here: an
# infrastructure fault or a lost lease on the last one fails it.
MAX_ATTEMPTS = 3
# How many ids one statement names at most (SQLite allows 32,766 bound parameters).
CHUNK = 500


class NotFound(LookupError):
    """No job with that id."""


class RetryWhileRunning(ValueError):
    """A retry of a job some of whose tasks are still running."""


class IdempotencyConflict(ValueError):
    """An Idempotency-Key reused for a different submission."""


@dataclass(frozen=True)
class Claim:
    task_id: int
    job_id: str
    index: int
    attempt: int
    spec: dict[str, Any]
    lease_expires: float
    tries: int = 1  # this attempt's place since the job was last retried (1 to MAX_ATTEMPTS)


def _hash(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True).encode("utf-8")).hexdigest()


@contextlib.contextmanager
def _writing(engine: Engine) -> Iterator[Session]:
    """A session in one write transaction (on SQLite, holding the write lock from its start)."""
    with Session(engine) as session, session.begin():
        if engine.dialect.name == "sqlite":
            session.execute(text("BEGIN IMMEDIATE"))
        yield session


def _lock_job(session: Session, job_id: str) -> JobRow | None:
    """The job, its row locked until the transaction ends (PostgreSQL), read afresh."""
    return session.get(JobRow, job_id, with_for_update=True, populate_existing=True)


def _set_state(row: JobRow | TaskRow, new: str, now: float) -> None:
    check("job" if isinstance(row, JobRow) else "task", row.state, new)
    row.state = new
    row.updated_at = now


def submit(
    engine: Engine,
    spec: dict[str, Any],
    tasks: Sequence[dict[str, Any]],
    *,
    priority: int = 0,
    idempotency_key: str | None = None,
    now: float | None = None,
) -> tuple[str, bool]:
    """The new job's id and True, or (with a key used before for the same submission) the
    existing job's id and False."""
    now = time.time() if now is None else now
    request_hash = _hash({"spec": spec, "tasks": list(tasks), "priority": priority})
    try:
        return _submit(engine, spec, tasks, priority, idempotency_key, request_hash, now)
    except IntegrityError:
        if idempotency_key is None:
            raise
        # The same key submitted at the same moment by another request, which won: its job.
        return _submit(engine, spec, tasks, priority, idempotency_key, request_hash, now)


def _submit(
    engine: Engine,
    spec: dict[str, Any],
    tasks: Sequence[dict[str, Any]],
    priority: int,
    idempotency_key: str | None,
    request_hash: str,
    now: float,
) -> tuple[str, bool]:
    with _writing(engine) as session:
        if idempotency_key is not None:
            existing = session.scalar(
                select(JobRow).where(JobRow.idempotency_key == idempotency_key)
            )
            if existing is not None:
                if existing.request_hash != request_hash:
                    raise IdempotencyConflict(
                        f"Idempotency-Key {idempotency_key!r} was used for another submission "
                        f"(job {existing.id})"
                    )
                return existing.id, False
        job = JobRow(
            id=uuid.uuid4().hex,
            idempotency_key=idempotency_key,
            request_hash=request_hash,
            state="queued",
            priority=priority,
            spec=spec,
            created_at=now,
            updated_at=now,
        )
        job.tasks = [
            TaskRow(index=i, state="queued", spec=t, attempt=0, created_at=now, updated_at=now)
            for i, t in enumerate(tasks)
        ]
        session.add(job)
        return job.id, True


def claim(
    engine: Engine,
    worker: str,
    lease_s: float,
    *,
    task_id: int | None = None,
    now: float | None = None,
    tries: int = 20,
) -> Claim | None:
    """The next queued task (or the task `task_id`, if it is queued), claimed for `worker`
    until `now + lease_s`; None when none is. A task waiting out its retry's backoff is not
    handed out before its time; one another worker claimed between the look and the update is
    skipped."""
    now = time.time() if now is None else now
    for _ in range(tries):
        with _writing(engine) as session:
            query = (
                select(TaskRow.id, TaskRow.attempt, TaskRow.job_id)
                .join(JobRow)
                .where(TaskRow.state == "queued", JobRow.state.in_(("queued", "active")))
                .where(or_(TaskRow.not_before.is_(None), TaskRow.not_before <= now))
                .order_by(JobRow.priority.desc(), JobRow.created_at, JobRow.id, TaskRow.index)
                .limit(1)
            )
            if task_id is not None:
                query = query.where(TaskRow.id == task_id)
            candidate = session.execute(query).first()
            if candidate is None:
                return None
            found, attempt, job_id = candidate
            job = _lock_job(session, job_id)
            if job is None or job.state not in ("queued", "active"):
                if task_id is not None:
                    return None
                continue  # canceled or failed meanwhile: look again
            check("task", "queued", "active")
            taken = session.execute(
                update(TaskRow)
                .where(TaskRow.id == found, TaskRow.state == "queued")
                .values(
                    state="active",
                    attempt=attempt + 1,
                    lease_owner=worker,
                    lease_expires=now + lease_s,
                    started_at=now,
                    finished_at=None,
                    updated_at=now,
                )  # fmt: skip
            )
            if taken.rowcount != 1:
                if task_id is not None:
                    return None
                continue  # another worker took it first: look again
            task = session.get_one(TaskRow, found, populate_existing=True)
            if job.state == "queued":
                _set_state(job, "active", now)
            return Claim(task.id, task.job_id, task.index, task.attempt, dict(task.spec),
                         now + lease_s, task.attempt - task.retry_base)  # fmt: skip
    return None


def heartbeat(
    engine: Engine,
    task_id: int,
    attempt: int,
    lease_s: float,
    *,
    progress: float | None = None,
    now: float | None = None,
) -> str:
    """Extend the lease of `attempt` of a task: "ok"; "cancel" when its job was canceled or
    failed (the worker stops its runner); "lost" when the attempt no longer holds the task."""
    now = time.time() if now is None else now
    with _writing(engine) as session:
        task = session.get(TaskRow, task_id)
        if task is None or task.attempt != attempt or task.state != "active":
            return "lost"
        if task.job.state in ("cancel-requested", "failed", "canceled"):
            return "cancel"
        task.lease_expires = now + lease_s
        task.updated_at = now
        if progress is not None:
            task.progress = max(0.0, min(1.0, progress))
        return "ok"


def finish(
    engine: Engine,
    task_id: int,
    attempt: int,
    state: str,
    *,
    result: dict[str, Any] | None = None,
    error: str | None = None,
    fault: str | None = None,
    backoff_s: float = 0.0,
    now: float | None = None,
) -> bool:
    """End `attempt` of a task as completed, failed, canceled, or queued again (a fault a retry
    may mend, not handed out again for `backoff_s`); `fault` is the kind of what ended it. False,
    and nothing changed, when that attempt no longer holds the task; a task of a
    cancel-requested job can only be canceled, so no artifact of it appears."""
    now = time.time() if now is None else now
    with _writing(engine) as session:
        found = session.get(TaskRow, task_id)
        if found is None:
            return False
        job = _lock_job(session, found.job_id)
        task = session.get_one(TaskRow, task_id, populate_existing=True)
        if job is None or task.attempt != attempt or task.state != "active":
            return False
        if job.state == "cancel-requested":
            state, result, fault = "canceled", None, "canceled"
        elif job.state != "active" and state in ("queued", "completed"):
            # Its job failed while it ran: it does not run again, and its result is dropped.
            state, result = "canceled", None
        _set_state(task, state, now)
        task.lease_owner = task.lease_expires = None
        task.finished_at = now
        if state == "completed":
            task.result, task.progress = result, 1.0
        task.not_before = now + backoff_s if state == "queued" and backoff_s > 0 else None
        task.error, task.fault = error, (None if state == "completed" else fault)
        _settle(task.job, now)
        return True


def requeue_expired(engine: Engine, *, now: float | None = None) -> list[int]:
    """Put every active task whose lease expired back in the queue (or fail it, when that was
    its last try; cancel it, when its job is being canceled): the ids queued again."""
    now = time.time() if now is None else now
    with Session(engine) as session:
        jobs = sorted(set(session.scalars(
            select(TaskRow.job_id).where(TaskRow.state == "active", TaskRow.lease_expires < now)
        )))  # fmt: skip
    queued = []
    for job_id in jobs:
        with _writing(engine) as session:
            job = _lock_job(session, job_id)
            if job is None:
                continue
            for task in job.tasks:
                if task.state != "active" or (task.lease_expires or now) >= now:
                    continue
                error = f"the lease of attempt {task.attempt} expired (its worker was lost)"
                if job.state != "active":
                    target = "canceled"
                elif task.attempt - task.retry_base >= MAX_ATTEMPTS:
                    target, error = "failed", f"{error} (attempt {task.attempt} of {MAX_ATTEMPTS})"
                else:
                    target = "queued"
                _set_state(task, target, now)
                task.lease_owner = task.lease_expires = None
                task.finished_at, task.fault, task.error = now, "lease", error
                if target == "queued":
                    queued.append(task.id)
            _settle(job, now)
    return queued


def cancel(engine: Engine, job_id: str, *, now: float | None = None) -> str:
    """Cancel a job: its queued tasks at once, its running ones when their workers stop them
    (they hear it at their next heartbeat). The job's new state; a finished job is left as it
    is."""
    now = time.time() if now is None else now
    with _writing(engine) as session:
        job = _lock_job(session, job_id)
        if job is None:
            raise NotFound(job_id)
        if job.state in ("completed", "failed", "canceled", "cancel-requested"):
            return job.state
        for task in job.tasks:
            if task.state == "queued":
                _set_state(task, "canceled", now)
        running = any(task.state == "active" for task in job.tasks)
        _set_state(job, "cancel-requested" if running else "canceled", now)
        return job.state


def retry(engine: Engine, job_id: str, *, now: float | None = None) -> str:
    """Queue a failed or canceled job again: its tasks that did not complete, each with its
    tries counted afresh. The new state. RetryWhileRunning while some of its tasks still run
    (a failed job's other tasks are being stopped)."""
    now = time.time() if now is None else now
    with _writing(engine) as session:
        job = _lock_job(session, job_id)
        if job is None:
            raise NotFound(job_id)
        check("job", job.state, "queued")
        if any(task.state == "active" for task in job.tasks):
            raise RetryWhileRunning(f"job {job_id} still has running tasks: retry it when they "
                                    "have stopped")  # fmt: skip
        for task in job.tasks:
            if task.state in ("failed", "canceled"):
                _set_state(task, "queued", now)
                task.error = task.fault = task.not_before = None
                task.retry_base = task.attempt
        job.error = None
        _set_state(job, "queued", now)
        return job.state


def _settle(job: JobRow, now: float) -> None:
    """The job's state, from its tasks' (after one of them changed)."""
    states = [task.state for task in job.tasks]
    if job.state == "cancel-requested":
        if "active" not in states:
            _set_state(job, "canceled", now)
        return
    if job.state != "active":
        return
    failed = [task for task in job.tasks if task.state == "failed"]
    if failed:
        for task in job.tasks:
            if task.state == "queued":
                _set_state(task, "canceled", now)
        job.error = f"task {failed[0].index}: {failed[0].error}"
        _set_state(job, "failed", now)
    elif all(state == "completed" for state in states):
        _set_state(job, "completed", now)
    elif all(state == "queued" for state in states):  # every lease expired, nothing done
        _set_state(job, "queued", now)


def queued_tasks(
    engine: Engine, *, job_id: str | None = None, dispatched_before: float | None = None
) -> list[int]:
    """The ids of the queued tasks (of one job; or only those last announced to the workers
    before `dispatched_before`, or never)."""
    query = (
        select(TaskRow.id)
        .join(JobRow)
        .where(TaskRow.state == "queued", JobRow.state.in_(("queued", "active")))
        .order_by(TaskRow.id)
    )
    if job_id is not None:
        query = query.where(TaskRow.job_id == job_id)
    if dispatched_before is not None:
        query = query.where(
            or_(TaskRow.dispatched_at.is_(None), TaskRow.dispatched_at < dispatched_before)
        )
    with Session(engine) as session:
        return list(session.scalars(query))


def mark_dispatched(engine: Engine, task_ids: Sequence[int], *, now: float | None = None) -> None:
    """Record that these tasks were announced to the workers now."""
    if not task_ids:
        return
    now = time.time() if now is None else now
    ids = list(task_ids)
    for start in range(0, len(ids), CHUNK):
        with Session(engine) as session, session.begin():
            chunk = ids[start : start + CHUNK]
            session.execute(update(TaskRow).where(TaskRow.id.in_(chunk)).values(dispatched_at=now))


def cached_render(engine: Engine, key: str) -> dict[str, Any] | None:
    """The result of a render with this content key, if one was made."""
    with Session(engine) as session:
        row = session.get(RenderRow, key)
        return None if row is None else dict(row.result)


def record_render(engine: Engine, key: str, result: dict[str, Any]) -> None:
    """Remember a render's result under its content key (the first one stays)."""
    # A task of the same content may have recorded it a moment before: its record stays.
    with contextlib.suppress(IntegrityError), Session(engine) as session, session.begin():
        if session.get(RenderRow, key) is None:
            session.add(RenderRow(key=key, result=result, created_at=time.time()))
