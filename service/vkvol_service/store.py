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
are, failed when one failed for good, canceled once no task of a cancel-requested job runs."""

from __future__ import annotations

import hashlib
import json
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Engine, or_, select, update
from sqlalchemy.orm import Session

from .db import JobRow, RenderRow, TaskRow
from .states import check

__all__ = [
    "Claim",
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


class NotFound(LookupError):
    """No job with that id."""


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


def _hash(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True).encode("utf-8")).hexdigest()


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
    with Session(engine) as session, session.begin():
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
        with Session(engine) as session, session.begin():
            query = (
                select(TaskRow.id, TaskRow.attempt)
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
            task_id, attempt = candidate
            check("task", "queued", "active")
            taken = session.execute(
                update(TaskRow)
                .where(TaskRow.id == task_id, TaskRow.state == "queued")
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
            task = session.get_one(TaskRow, task_id)
            session.refresh(task)
            if task.job.state == "queued":
                _set_state(task.job, "active", now)
            return Claim(task.id, task.job_id, task.index, task.attempt, dict(task.spec),
                         now + lease_s)  # fmt: skip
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
    with Session(engine) as session, session.begin():
        task = session.get(TaskRow, task_id)
        if task is None or task.attempt != attempt or task.state != "active":
            return "lost"
        if task.job.state in ("cancel-requested", "failed"):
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
    with Session(engine) as session, session.begin():
        task = session.get(TaskRow, task_id)
        if task is None or task.attempt != attempt or task.state != "active":
            return False
        if task.job.state == "cancel-requested":
            state, result, fault = "canceled", None, "canceled"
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
    """Put every active task whose lease expired back in the queue: the ids queued again."""
    now = time.time() if now is None else now
    with Session(engine) as session, session.begin():
        expired = session.scalars(
            select(TaskRow).where(TaskRow.state == "active", TaskRow.lease_expires < now)
        ).all()
        jobs, queued = {}, []
        for task in expired:
            target = "canceled" if task.job.state == "cancel-requested" else "queued"
            _set_state(task, target, now)
            task.lease_owner = task.lease_expires = None
            task.finished_at, task.fault = now, "lease"
            task.error = f"the lease of attempt {task.attempt} expired (its worker was lost)"
            jobs[task.job_id] = task.job
            if target == "queued":
                queued.append(task.id)
        for job in jobs.values():
            _settle(job, now)
        return queued


def cancel(engine: Engine, job_id: str, *, now: float | None = None) -> str:
    """Cancel a job: its queued tasks at once, its running ones when their workers stop them
    (they hear it at their next heartbeat). The job's new state; a finished job is left as it
    is."""
    now = time.time() if now is None else now
    with Session(engine) as session, session.begin():
        job = session.get(JobRow, job_id)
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
    """Queue a failed or canceled job again: its tasks that did not complete. The new state."""
    now = time.time() if now is None else now
    with Session(engine) as session, session.begin():
        job = session.get(JobRow, job_id)
        if job is None:
            raise NotFound(job_id)
        check("job", job.state, "queued")
        for task in job.tasks:
            if task.state in ("failed", "canceled"):
                _set_state(task, "queued", now)
                task.error = task.fault = task.not_before = None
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
    query = select(TaskRow.id).where(TaskRow.state == "queued").order_by(TaskRow.id)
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
    with Session(engine) as session, session.begin():
        session.execute(
            update(TaskRow).where(TaskRow.id.in_(list(task_ids))).values(dispatched_at=now)
        )


def cached_render(engine: Engine, key: str) -> dict[str, Any] | None:
    """The result of a render with this content key, if one was made."""
    with Session(engine) as session:
        row = session.get(RenderRow, key)
        return None if row is None else dict(row.result)


def record_render(engine: Engine, key: str, result: dict[str, Any]) -> None:
    """Remember a render's result under its content key (the first one stays)."""
    with Session(engine) as session, session.begin():
        if session.get(RenderRow, key) is None:
            session.add(RenderRow(key=key, result=result, created_at=time.time()))
