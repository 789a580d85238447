"""The HTTP API under /v1 (FastAPI), its OpenAPI document at /v1/openapi.json. In the embedded
mode it runs the worker pool in process; the state is in the database either way.

    POST /v1/jobs                 submit (Idempotency-Key: the same job on a retry)
    GET  /v1/jobs                 list, filtered by ?state=
    GET  /v1/jobs/{id}            one job with its tasks, their states and progress
    POST /v1/jobs/{id}/cancel     cancel (it sticks)
    POST /v1/jobs/{id}/retry      queue a failed or canceled job again
    GET  /v1/artifacts/{file}     an artifact by content (SHA256.exr, .png, .json), with ETag
    GET  /v1/health               no token needed
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import json
import mimetypes
import os
import threading
from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Annotated, Any, BinaryIO, Literal

import tomli_w
from fastapi import Depends, FastAPI, Header, HTTPException, Query, Response
from fastapi.responses import JSONResponse, StreamingResponse
from pydantic import BaseModel, ConfigDict, Field, StringConstraints, model_validator
from sqlalchemy import select
from sqlalchemy.orm import Session
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from vkvol.files import write_text
from vkvol.scene import SceneError

from .artifacts import ArtifactStore
from .db import JobRow, open_database
from .jobfiles import finalize
from .live import add_live_routes
from .outputs import OUTPUTS
from .queue import Polling, Queue, RedisQueue
from .retention import keep_pruning
from .settings import MAX_REQUEST_BYTES, ServiceSettings
from .states import ENDED, JOB_STATES, IllegalTransition
from .store import (
    IdempotencyConflict,
    NotFound,
    RetryWhileRunning,
    cancel,
    queued_tasks,
    retry,
)
from .tasks import OutsideRoots, submit_job
from .worker import Worker

__all__ = ["create_app"]

MAX_SCENE_CHARS = 256 * 1024
MAX_LIST = 500
MAX_FILES = 16
# A file name without a folder, and a relative path of such names: no part starts with a dot,
# so nothing a request names escapes its scene's folder.
FILE_NAME = r"^[A-Za-z0-9_-][A-Za-z0-9._-]{0,99}$"
FILE_PATH = r"^([A-Za-z0-9_-][A-Za-z0-9._-]{0,99}/){0,4}[A-Za-z0-9_-][A-Za-z0-9._-]{0,99}$"


class JobRequest(BaseModel):
    """A render job: a scene (its TOML, or a file below one of the server's scene roots),
    `--set` overrides, an optional sweep and a priority."""

    model_config = ConfigDict(extra="forbid")

    scene_toml: str | None = Field(default=None, max_length=MAX_SCENE_CHARS)
    # The same tables as JSON (written as TOML for the scene loader: one scene format).
    scene: dict[str, Any] | None = None
    scene_file: str | None = Field(default=None, max_length=4096)
    # The name of an inline scene (a file's stem): its images are named after it.
    name: str = Field(default="scene", pattern=FILE_NAME)
    # Files an inline scene names (a user GLSL volume function, its includes), by their paths
    # relative to the scene; each within the service's max_source_bytes.
    files: dict[Annotated[str, StringConstraints(pattern=FILE_PATH)], str] = Field(
        default_factory=dict, max_length=MAX_FILES
    )
    set: list[str] = Field(default_factory=list, max_length=200)
    sweep: dict[str, list[Any] | str] | None = Field(default=None, max_length=16)
    priority: int = Field(default=0, ge=-100, le=100)
    # What the job lists for download (its images' EXR and PNG, its report, its flipbook).
    outputs: list[Literal["exr", "png", "report", "flipbook"]] = Field(
        default_factory=lambda: list(OUTPUTS), min_length=1, max_length=4
    )

    @model_validator(mode="after")
    def _one_scene(self) -> JobRequest:
        given = [self.scene_toml is not None, self.scene is not None, self.scene_file is not None]
        if sum(given) != 1:
            raise ValueError("give exactly one of scene_toml, scene and scene_file")
        if self.files and self.scene_file is not None:
            raise ValueError("files go with an inline scene (scene_toml or scene)")
        if f"{self.name}.toml" in self.files:
            raise ValueError(f"files: {self.name}.toml is the scene's own name")
        return self


class ErrorOut(BaseModel):
    """Every 4xx: what is at fault, as a sentence, as {"field", "problems"} for a scene the
    schema or a limit refused, or as FastAPI's list of request validation errors."""

    detail: str | dict[str, Any] | list[dict[str, Any]]


def _errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    meaning = {400: "a body that is not JSON", 401: "no valid bearer token",
               403: "a file outside what the service may read",
               404: "no such job or artifact", 409: "a conflict with the job's state or key",
               413: "the request body is over MAX_REQUEST_BYTES",
               422: "a field, a scene or a limit refused"}  # fmt: skip
    return {code: {"model": ErrorOut, "description": meaning[code]} for code in codes}


NOT_FOUND = _errors(404)
# The same for a route whose own answers are not JSON (an event stream): its 404 is.
JSON_NOT_FOUND = {404: {"description": "no such job", "content": {"application/json": {
    "schema": {"$ref": "#/components/schemas/ErrorOut"}}}}}  # fmt: skip


class TaskOut(BaseModel):
    index: int
    name: str  # the image's name: the scene file's stem, and the point's number in a sweep
    overrides: list[str]  # the scene's `--set` overrides that make this point
    state: str
    attempt: int
    progress: float
    error: str | None
    result: dict[str, Any] | None


class JobOut(BaseModel):
    id: str
    state: Literal["queued", "active", "cancel-requested", "canceled", "completed", "failed"]
    priority: int
    error: str | None
    created_at: float
    updated_at: float
    spec: dict[str, Any]
    progress: float  # the share of its tasks that ended
    # The whole job's artifacts once it completed (kind: artifact file name).
    artifacts: dict[str, str] | None
    tasks: list[TaskOut]


class ArtifactOut(BaseModel):
    kind: Literal["exr", "png", "report", "flipbook", "flipbook_exr"]
    name: str  # a file name to save it as
    file: str  # its name in the store: the SHA-256 of its bytes and its suffix
    url: str
    task: int | None  # the task whose image it is; None for the job's own
    bytes: int | None  # None when retention removed it


def _sent(file: BinaryIO, chunk: int = 1 << 20) -> Iterator[bytes]:
    """An open file's bytes, in chunks, closed at the end (or when the client goes)."""
    with file:
        while data := file.read(chunk):
            yield data


def _job_out(job: JobRow) -> JobOut:
    return JobOut(
        id=job.id, state=job.state, priority=job.priority, error=job.error,  # type: ignore[arg-type]
        created_at=job.created_at, updated_at=job.updated_at, spec=job.spec,
        progress=sum(t.state in ENDED for t in job.tasks) / max(1, len(job.tasks)),
        artifacts=job.artifacts,
        tasks=[TaskOut(index=t.index, name=t.spec["name"], overrides=t.spec["overrides"],
                       state=t.state, attempt=t.attempt, progress=t.progress, error=t.error,
                       result=t.result) for t in job.tasks],
    )  # fmt: skip


class BodyLimit:
    """413 for a request body over `limit` bytes, by its Content-Length or, for a chunked one,
    by counting what arrives (ASGI middleware: nothing past the limit is read into memory)."""

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        too_large = JSONResponse(status_code=413, content={
            "detail": f"request body over {self.limit} bytes (MAX_REQUEST_BYTES)"})  # fmt: skip
        length = Headers(scope=scope).get("content-length")
        if length is not None and (not length.isdigit() or int(length) > self.limit):
            await too_large(scope, receive, send)
            return
        seen, started, refused = 0, False, False

        async def counted() -> Message:
            nonlocal seen, refused
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit and not refused:
                    refused = True
                    if not started:
                        await too_large(scope, receive, send)
                    # The app hears a client that went away; its answer to that is dropped.
                    return {"type": "http.disconnect"}
            return message

        async def sending(message: Message) -> None:
            nonlocal started
            if refused:
                return
            started = started or message["type"] == "http.response.start"
            await send(message)

        await self.app(scope, counted, sending)


def create_app(settings: ServiceSettings, *, runner: Path | None = None) -> FastAPI:
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    engine = open_database(settings.url)
    store = ArtifactStore(settings.data_dir / "artifacts")
    scenes = settings.data_dir / "scenes"
    queue: Queue = RedisQueue(settings.broker_url, engine) if settings.broker_url else Polling()

    @contextlib.asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        worker = None
        if settings.workers and settings.broker_url is None:
            worker = Worker(engine, store, threads=settings.workers, lease_s=settings.lease_s,
                            timeout_s=settings.timeout_s, runner=runner,
                            memory_limit=settings.memory_limit).start()  # fmt: skip
        stop = threading.Event()
        pruner = None
        if settings.retention_days or settings.retention_gb:
            pruner = threading.Thread(target=keep_pruning, args=(engine, store, stop), kwargs={
                "max_age_s": settings.retention_days and settings.retention_days * 86400,
                "max_bytes": settings.retention_gb and int(settings.retention_gb * 1e9),
                "grace_s": settings.retention_grace_s, "every_s": settings.retention_every_s,
            }, daemon=True)  # fmt: skip
            pruner.start()
        try:
            yield
        finally:
            stop.set()
            if worker is not None:
                worker.stop()
            if pruner is not None:
                pruner.join()

    app = FastAPI(title="vkvol render jobs", version="1", openapi_url="/v1/openapi.json",
                  docs_url="/v1/docs", redoc_url=None, lifespan=lifespan,
                  responses=_errors(400, 401, 413, 422))  # fmt: skip

    app.add_middleware(BodyLimit, limit=MAX_REQUEST_BYTES)

    def authorized(authorization: Annotated[str | None, Header()] = None) -> None:
        if settings.token is None:
            return
        scheme, _, given = (authorization or "").partition(" ")
        expected = settings.token.encode("utf-8")
        if scheme.lower() != "bearer" or not hmac.compare_digest(given.encode("utf-8"), expected):
            raise HTTPException(401, "a bearer token is needed (Authorization: Bearer TOKEN)",
                                headers={"WWW-Authenticate": "Bearer"})  # fmt: skip

    guarded = [Depends(authorized)]

    @app.get("/v1/health")
    def health() -> dict[str, str]:
        return {"status": "ok"}

    def scene_path(request: JobRequest) -> tuple[Path, list[Path]]:
        """The scene's file, and the folders whose files it may name."""
        if request.scene is not None:
            try:
                request.scene_toml = tomli_w.dumps(request.scene)
            except (TypeError, ValueError) as problem:
                raise HTTPException(422, {"field": "scene", "problems": [
                    f"scene: cannot be a TOML scene: {problem}"]}) from None  # fmt: skip
            if len(request.scene_toml) > MAX_SCENE_CHARS:
                over = f"scene: over {MAX_SCENE_CHARS} characters as TOML (MAX_SCENE_CHARS)"
                raise HTTPException(422, {"field": "scene", "problems": [over]})
        if request.scene_toml is not None:
            for name, text in request.files.items():
                size = len(text.encode("utf-8"))
                if size > settings.max_source_bytes:
                    raise HTTPException(422, f"files: {name} is {size} bytes, over the limit of "
                                        f"{settings.max_source_bytes} "
                                        "(VKVOL_SERVICE_MAX_SOURCE_BYTES)")  # fmt: skip
            # The folder is named by everything in it, so that a scene and its files are
            # written once and never changed.
            named = json.dumps([request.scene_toml, request.files], sort_keys=True)
            digest = hashlib.sha256(named.encode("utf-8")).hexdigest()
            path = scenes / digest / f"{request.name}.toml"
            if not path.is_file():
                for name, text in request.files.items():
                    write_text(path.parent / name, text)
                write_text(path, request.scene_toml)
            return path, [path.parent]
        assert request.scene_file is not None
        path = Path(request.scene_file).resolve()
        if not any(path.is_relative_to(root.resolve()) for root in settings.scene_roots):
            raise HTTPException(
                403, f"scene_file: {request.scene_file} is not below a scene root of the server"
            )
        if not path.is_file():
            raise HTTPException(422, f"scene_file: {request.scene_file} is not a file")
        return path, list(settings.scene_roots)

    @app.post("/v1/jobs", status_code=201, dependencies=guarded, response_model=JobOut,
              responses={200: {"model": JobOut, "description": "the job an Idempotency-Key "
                               "made before"}, **_errors(403, 409)})  # fmt: skip
    def submit(
        request: JobRequest,
        response: Response,
        idempotency_key: Annotated[str | None, Header(max_length=200)] = None,
    ) -> JobOut:
        path, roots = scene_path(request)
        try:
            job_id, made = submit_job(engine, path, request.set, request.sweep,
                                      priority=request.priority, queue=queue,
                                      limits=settings.limits, outputs=request.outputs,
                                      roots=roots,
                                      idempotency_key=idempotency_key)  # fmt: skip
        except OutsideRoots as problem:
            raise HTTPException(403, {"field": "scene", "problems": problem.problems}) from None
        except SceneError as problem:
            if request.scene_file is None:  # the service's own folder for it says nothing
                problem.problems = [p.replace(f"{path.parent}/", "") for p in problem.problems]
            field = "sweep" if request.sweep and "sweep" in str(problem.problems) else "scene"
            raise HTTPException(422, {"field": field, "problems": problem.problems}) from None
        except IdempotencyConflict as problem:
            raise HTTPException(409, str(problem)) from None
        if not made:
            response.status_code = 200
        return get_job(job_id)

    @app.get("/v1/jobs", dependencies=guarded)
    def list_jobs(
        state: Annotated[str | None, Query()] = None,
        limit: Annotated[int, Query(ge=1, le=MAX_LIST)] = 100,
    ) -> list[JobOut]:
        if state is not None and state not in JOB_STATES:
            raise HTTPException(422, f"state: {state!r} is not one of {', '.join(JOB_STATES)}")
        with Session(engine) as session:
            query = select(JobRow).order_by(JobRow.created_at.desc()).limit(limit)
            if state is not None:
                query = query.where(JobRow.state == state)
            return [_job_out(job) for job in session.scalars(query)]

    @app.get("/v1/jobs/{job_id}", dependencies=guarded, responses=NOT_FOUND)
    def get_job(job_id: str) -> JobOut:
        with Session(engine) as session:
            job = session.get(JobRow, job_id)
            if job is None:
                raise HTTPException(404, f"no job {job_id}")
            if not (job.state == "completed" and job.artifacts is None):
                return _job_out(job)
        # Completed a moment ago, and its last worker has not made its report and flipbook
        # yet (or was lost): made here, so that a completed job is never shown without them.
        finalize(engine, job_id, store)
        return get_job(job_id)

    @app.get("/v1/jobs/{job_id}/artifacts", dependencies=guarded, responses=NOT_FOUND)
    def list_artifacts(job_id: str) -> list[ArtifactOut]:
        """The job's artifacts that its `outputs` ask for: each image's EXR and PNG (once its
        task completed), and the report and flipbook once the job completed."""
        job = get_job(job_id)
        wanted = set(job.spec.get("outputs", OUTPUTS))
        listed = []
        for task in job.tasks:
            for image in (task.result or {}).get("images", []):
                for kind in ("exr", "png"):
                    if kind in wanted:
                        listed.append(_artifact(kind, f"{image['name']}.{kind}",
                                                f"{image[kind]}.{kind}", task.index))  # fmt: skip
        stem = Path(job.spec["scene_path"]).stem
        for kind, file in (job.artifacts or {}).items():
            output = kind.partition("_")[0]  # flipbook_exr: the flipbook's EXR
            if output in wanted:
                suffix = file.partition(".")[2]
                listed.append(_artifact(kind, f"{stem}-{output}.{suffix}", file, None))
        return listed

    def _artifact(kind: str, name: str, file: str, task: int | None) -> ArtifactOut:
        digest, _, suffix = file.partition(".")
        path = store.path(digest, f".{suffix}")
        try:  # retention may have removed it, or remove it now
            size: int | None = path.stat().st_size
        except FileNotFoundError:
            size = None
        return ArtifactOut(kind=kind, name=name, file=file, url=f"/v1/artifacts/{file}",
                           task=task, bytes=size)  # fmt: skip

    @app.post("/v1/jobs/{job_id}/cancel", dependencies=guarded, responses=NOT_FOUND)
    def cancel_job(job_id: str) -> JobOut:
        try:
            cancel(engine, job_id)
        except NotFound:
            raise HTTPException(404, f"no job {job_id}") from None
        return get_job(job_id)

    @app.post("/v1/jobs/{job_id}/retry", dependencies=guarded, responses=_errors(404, 409))
    def retry_job(job_id: str) -> JobOut:
        try:
            retry(engine, job_id)
        except NotFound:
            raise HTTPException(404, f"no job {job_id}") from None
        except (IllegalTransition, RetryWhileRunning) as problem:
            raise HTTPException(409, str(problem)) from None
        queue.send(queued_tasks(engine, job_id=job_id))
        return get_job(job_id)

    @app.get("/v1/artifacts/{name}", dependencies=guarded, responses={
        200: {"content": {"application/octet-stream": {}, "image/png": {},
                          "application/json": {}}, "description": "the file"},
        304: {"description": "not modified (If-None-Match)"}, **NOT_FOUND})  # fmt: skip
    def artifact(name: str, if_none_match: Annotated[str | None, Header()] = None) -> Response:
        digest, dot, suffix = name.partition(".")
        if len(digest) != 64 or not all(c in "0123456789abcdef" for c in digest) or not dot:
            raise HTTPException(404, f"no artifact {name}")
        path = store.path(digest, f".{suffix}")
        etag = f'"{digest}"'
        # Opened before the answer starts, and sent from that open file: retention may delete
        # the file meanwhile, and an open file keeps its bytes (a FileResponse would open it
        # again after sending its length, and cut the answer).
        try:
            file = open(path, "rb")  # noqa: SIM115 - closed by `_sent` (or just below)
        except (FileNotFoundError, IsADirectoryError):
            raise HTTPException(404, f"no artifact {name}") from None
        if if_none_match == etag:
            file.close()
            return Response(status_code=304, headers={"ETag": etag})
        size = os.fstat(file.fileno()).st_size
        media = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
        return StreamingResponse(_sent(file), media_type=media,
                                 headers={"ETag": etag, "Content-Length": str(size)})  # fmt: skip

    add_live_routes(app, engine, guarded, store)
    return app
