"""What the service shows as it happens, read from its database so that it is right in both
modes (in the Redis mode the workers are other processes): server-sent events for one job and
for the list of jobs, Prometheus metrics computed at scrape time, and the web page that shows
them.

    GET /v1/jobs/{id}/events   `job` events: the job as GET /v1/jobs/{id} gives it, at once and
                               on each change; the stream ends after the one that shows it ended
    GET /v1/events             `jobs` events: the latest 100 jobs in brief, at once and on each
                               change, until the client goes away
    GET /metrics               Prometheus text format
    GET /, /jobs/{id}          the page (web/index.html; its files under /web/)

The streams poll the database (one short read every POLL_S, in a thread, so the event loop
never waits on it) and send an event only when what it holds changed; FastAPI's
EventSourceResponse sends a keep-alive comment after 15 s without one."""

from __future__ import annotations

import json
from collections.abc import AsyncIterator, Iterable, Sequence
from pathlib import Path
from typing import Any

import anyio
from fastapi import Depends, FastAPI, HTTPException, Response
from fastapi.responses import FileResponse
from fastapi.sse import EventSourceResponse, ServerSentEvent
from fastapi.staticfiles import StaticFiles
from prometheus_client import CONTENT_TYPE_PLAIN_0_0_4, generate_latest
from prometheus_client.core import (
    CounterMetricFamily,
    GaugeMetricFamily,
    HistogramMetricFamily,
    Metric,
)
from prometheus_client.registry import CollectorRegistry
from sqlalchemy import Connection, Engine, Select, and_, case, func, select
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from .artifacts import ArtifactStore
from .db import JobRow, TaskRow
from .jobfiles import finalize
from .states import ENDED, JOB_STATES, TASK_STATES

__all__ = ["DURATION_BUCKETS_S", "LIST_SIZE", "POLL_S", "ServiceCollector", "add_live_routes"]

# How often a stream looks at the database for a change.
POLL_S = 0.25
# How many jobs, newest first, the `jobs` event lists.
LIST_SIZE = 100
# The buckets of vkvol_task_duration_seconds: a 32x32 preview takes under 0.1 s on lavapipe
# (a runner process, its device made), a flipbook of a procedural fireball minutes; 600 s is a
# render's default timeout.
DURATION_BUCKETS_S = (
    0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 120.0, 300.0, 600.0,
)  # fmt: skip
WEB = Path(__file__).parent / "web"
# The page loads nothing from elsewhere; its images are blob URLs made from fetched artifacts.
PAGE_POLICY = (
    "default-src 'self'; img-src 'self' blob:; object-src 'none'; base-uri 'none'; "
    "frame-ancestors 'none'"
)


def _changes(column: Any) -> tuple[Any, Any]:
    # The sum as well as the largest: a change written by a machine whose clock is behind the
    # last writer's still changes the sum.
    return func.max(column), func.sum(column)


def _job_signature(engine: Engine, job_id: str) -> tuple[Any, ...] | None:
    """What changes whenever the job or one of its tasks does; None for no such job."""
    query = (
        select(JobRow.updated_at, *_changes(TaskRow.updated_at))
        .select_from(JobRow)
        .outerjoin(TaskRow, TaskRow.job_id == JobRow.id)
        .where(JobRow.id == job_id)
        .group_by(JobRow.id, JobRow.updated_at)
    )
    with engine.connect() as connection:
        row = connection.execute(query).first()
    return None if row is None else tuple(row)


def _jobs_signature(engine: Engine) -> tuple[Any, ...]:
    """What changes whenever any job or task does (or a job is made)."""
    columns = (*_changes(JobRow.updated_at), *_changes(TaskRow.updated_at))
    query = select(*(select(column).scalar_subquery() for column in columns))
    with engine.connect() as connection:
        return tuple(connection.execute(query).one())


def jobs_brief(engine: Engine, limit: int = LIST_SIZE) -> list[dict[str, Any]]:
    """The latest `limit` jobs, newest first, each as the page's list shows it: id, state,
    progress (the share of its tasks that ended), task count, name (its scene's), the PNG of
    its first completed task (an artifact name) and created_at."""
    with Session(engine) as session:
        jobs = session.execute(
            select(JobRow.id, JobRow.state, JobRow.spec, JobRow.created_at)
            .order_by(JobRow.created_at.desc(), JobRow.id)
            .limit(limit)
        ).all()
        ids = [job.id for job in jobs]
        ended = func.sum(case((TaskRow.state.in_(ENDED), 1), else_=0))
        counts = {
            job_id: (total, done or 0)
            for job_id, total, done in session.execute(
                select(TaskRow.job_id, func.count(), ended)
                .where(TaskRow.job_id.in_(ids))
                .group_by(TaskRow.job_id)
            )
        }
        first = (
            select(TaskRow.job_id, func.min(TaskRow.index).label("first_index"))
            .where(TaskRow.job_id.in_(ids), TaskRow.state == "completed")
            .group_by(TaskRow.job_id)
            .subquery()
        )
        joined = select(TaskRow.job_id, TaskRow.result).join(
            first, and_(TaskRow.job_id == first.c.job_id, TaskRow.index == first.c.first_index)
        )
        results = {job_id: result for job_id, result in session.execute(joined).tuples()}
    brief = []
    for job in jobs:
        total, done = counts.get(job.id, (0, 0))
        images = (results.get(job.id) or {}).get("images") or [{}]
        png = images[0].get("png")
        brief.append(
            {
                "id": job.id,
                "state": job.state,
                "progress": done / max(1, total),
                "tasks": total,
                "name": Path(job.spec.get("scene_path", "scene")).stem,
                "thumbnail": f"{png}.png" if png else None,
                "created_at": job.created_at,
            }
        )
    return brief


def _counts(connection: Connection, query: Select[Any]) -> dict[str, int]:
    return {key: int(n) for key, n in connection.execute(query).tuples()}


class ServiceCollector:
    """The service's metrics, computed from the database at each scrape (a prometheus-client
    custom collector), so that they count every worker's tasks, in process or not."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine

    def collect(self) -> Iterable[Metric]:
        duration = TaskRow.finished_at - TaskRow.started_at
        timed = select(
            func.count(),
            func.coalesce(func.sum(duration), 0.0),
            *(func.coalesce(func.sum(case((duration <= bound, 1), else_=0)), 0)
              for bound in DURATION_BUCKETS_S),
        ).where(TaskRow.state == "completed", TaskRow.started_at.is_not(None),
                TaskRow.finished_at.is_not(None))  # fmt: skip
        faulted = select(TaskRow.fault, func.count()).where(TaskRow.fault.is_not(None))
        with self.engine.connect() as connection:
            jobs = _counts(connection, select(JobRow.state, func.count()).group_by(JobRow.state))
            tasks = _counts(connection, select(TaskRow.state, func.count()).group_by(TaskRow.state))
            faults = _counts(connection, faulted.group_by(TaskRow.fault))
            attempts = connection.execute(
                select(func.coalesce(func.sum(TaskRow.attempt), 0))
            ).scalar_one()
            count, total_s, *within = connection.execute(timed).one()

        by_state = GaugeMetricFamily("vkvol_jobs", "Jobs by state.", labels=["state"])
        for state in JOB_STATES:
            by_state.add_metric([state], jobs.get(state, 0))
        yield by_state
        task_states = GaugeMetricFamily(
            "vkvol_tasks", "Tasks by state (queued: the queue's depth).", labels=["state"]
        )
        for state in TASK_STATES:
            task_states.add_metric([state], tasks.get(state, 0))
        yield task_states
        buckets = [(f"{bound:g}", n) for bound, n in zip(DURATION_BUCKETS_S, within, strict=True)]
        yield HistogramMetricFamily(
            "vkvol_task_duration_seconds",
            "The latest attempt of each completed task, from its claim to its end (a task "
            "taken from the render cache counts with its short time).",
            buckets=[*buckets, ("+Inf", count)],
            sum_value=float(total_s),
        )
        # The tasks, in any state, whose latest attempt ended by this kind of fault: a gauge
        # under a counter's name, since it falls when such a task is retried and completes.
        by_fault = GaugeMetricFamily(
            "vkvol_task_faults_total",
            "Tasks whose latest attempt ended by this kind of fault (scene, prepare, runner, "
            "timeout, crash, killed, memory, lease, canceled).",
            labels=["kind"],
        )
        for kind, n in sorted(faults.items()):
            by_fault.add_metric([kind], n)
        yield by_fault
        yield CounterMetricFamily(
            "vkvol_task_attempts", "Attempts of every task (claims), retries included.",
            value=attempts,
        )  # fmt: skip


def add_live_routes(
    app: FastAPI, engine: Engine, guarded: Sequence[Any], store: ArtifactStore
) -> None:
    """Add the event streams, /metrics (both behind `guarded`, the API's token) and the page."""
    from .api import JSON_NOT_FOUND, JobOut, _job_out  # called from create_app: no cycle

    def read_job(job_id: str) -> JobOut | None:
        with Session(engine) as session:
            job = session.get(JobRow, job_id)
            if job is None:
                return None
            if not (job.state == "completed" and job.artifacts is None):
                return _job_out(job)
        # As GET /v1/jobs/{id}: a completed job is never shown without its report and
        # flipbook, which its last worker may not have made yet.
        finalize(engine, job_id, store)
        return read_job(job_id)

    def known_job(job_id: str) -> None:
        if _job_signature(engine, job_id) is None:
            raise HTTPException(404, f"no job {job_id}")

    # The token is checked first, so that a caller without it learns nothing of which jobs exist.
    @app.get("/v1/jobs/{job_id}/events", dependencies=[*guarded, Depends(known_job)],
             response_class=EventSourceResponse, responses=JSON_NOT_FOUND)  # fmt: skip
    async def job_events(job_id: str) -> AsyncIterator[ServerSentEvent]:
        """`job` events: the job, at once and on each change; the stream ends after the event
        that shows it completed, failed or canceled."""
        seen: tuple[Any, ...] | None = None
        sent = None
        while True:
            signature = await run_in_threadpool(_job_signature, engine, job_id)
            if signature != seen:
                seen = signature
                job = await run_in_threadpool(read_job, job_id)
                if job is None:
                    return
                # A heartbeat changes a task's updated_at every second without changing what
                # the job shows: only a change the client can see is sent.
                payload = job.model_dump_json()
                if payload != sent:
                    sent = payload
                    yield ServerSentEvent(event="job", raw_data=payload)
                if job.state in ENDED:
                    return
            await anyio.sleep(POLL_S)

    @app.get("/v1/events", dependencies=list(guarded), response_class=EventSourceResponse)
    async def jobs_events() -> AsyncIterator[ServerSentEvent]:
        """`jobs` events: the latest jobs in brief (id, state, progress, tasks, name, thumbnail,
        created_at), newest first, at once and on each change, until the client goes away."""
        seen: tuple[Any, ...] | None = None
        sent = None
        while True:
            signature = await run_in_threadpool(_jobs_signature, engine)
            if signature != seen:
                seen = signature
                payload = json.dumps(await run_in_threadpool(jobs_brief, engine))
                if payload != sent:
                    sent = payload
                    yield ServerSentEvent(event="jobs", raw_data=payload)
            await anyio.sleep(POLL_S)

    registry = CollectorRegistry()
    registry.register(ServiceCollector(engine))

    @app.get("/metrics", dependencies=list(guarded), include_in_schema=False)
    def metrics() -> Response:
        return Response(generate_latest(registry), media_type=CONTENT_TYPE_PLAIN_0_0_4)

    def page() -> FileResponse:
        return FileResponse(
            WEB / "index.html",
            headers={"Content-Security-Policy": PAGE_POLICY, "Cache-Control": "no-cache"},
        )

    app.get("/", include_in_schema=False)(page)
    app.get("/jobs/{job_id}", include_in_schema=False)(page)
    app.mount("/web", StaticFiles(directory=WEB), name="web")
