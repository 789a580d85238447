"""A job split into tasks, and `run_task`, the one path that executes a task (the embedded
worker pool and the workers on other machines alike).

A job is a scene file with `--set` overrides and an optional sweep (`{KEY: [V1, ...] or
"START:STOP:COUNT"}`, the sweep tool's parameters); each sweep point is a task, checked by the
scene schema when the job is planned, so a bad key or value is refused at submission. A task
is rendered by the runner as a subprocess under its --timeout and a watchdog, while a thread
heartbeats its lease: a canceled job (or a lease that was lost) stops the runner at once. Its
EXR, PNG and manifest go into the artifact store by content. A scene or shader error fails the
task (a retry cannot mend it); a runner that crashed, was killed or timed out is an
infrastructure fault, and the task goes back to the queue while attempts remain."""

from __future__ import annotations

import functools
import logging
import shutil
import tempfile
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel
from sqlalchemy import Engine
from vkvol.bake import BakeError
from vkvol.job.build import ASSETS_DIR, build_job, job_json, write_job
from vkvol.job.stage import StageError, Stager, file_digest, include_closure
from vkvol.runner import (
    RunnerError,
    RunnerKilled,
    RunnerNotFoundError,
    RunnerOutOfMemory,
    RunnerStopped,
    find_runner,
    run_render,
)
from vkvol.runner.process import EXIT_TIMEOUT
from vkvol.scene import Scene, SceneError, load_scene
from vkvol.sweep.expand import expand, sweep_size
from vkvol.sweep.keys import canonical, sha256
from vkvol.sweep.params import as_override, table_params

from .artifacts import ArtifactStore
from .jobfiles import finalize
from .outputs import OUTPUTS
from .queue import Queue
from .store import (
    MAX_ATTEMPTS,
    Claim,
    cached_render,
    finish,
    heartbeat,
    queued_tasks,
    record_render,
    submit,
)

__all__ = ["BACKOFF_S", "MAX_ATTEMPTS", "MAX_TASKS", "Limits", "OutsideRoots", "backoff_s",
           "plan_tasks", "run_task", "submit_job"]  # fmt: skip

_log = logging.getLogger(__name__)

# A job of more renders than this is refused when it is planned (a bound that names itself).
MAX_TASKS = 1000
# Infrastructure faults (a crash, the watchdog, a timeout) are retried until the task's
# MAX_ATTEMPTS-th try (store.py), try N + 1 waiting BACKOFF_S * 2 ** (N - 1) seconds after try N.
BACKOFF_S = 2.0


@functools.lru_cache(maxsize=8)
def _digest_of(path: Path, _signature: tuple[int, int, int, int]) -> str:
    return file_digest(path)


def runner_digest(path: Path) -> str:
    """The SHA-256 of the runner binary, read again only when the file changed (its device,
    inode, size or time): hashing the 79 MB binary took 0.3-0.46 s of every task (measured)."""
    info = path.stat()
    return _digest_of(path.resolve(), (info.st_dev, info.st_ino, info.st_size, info.st_mtime_ns))


def backoff_s(attempt: int) -> float:
    """How long a task waits before the attempt after `attempt` (exponential backoff)."""
    return BACKOFF_S * 2 ** (attempt - 1)


@dataclass(frozen=True)
class Limits:
    """What one job may ask of the service; each is named by its setting when exceeded."""

    max_tasks: int = MAX_TASKS  # renders in one job (sweep points)
    max_pixels: int = 4096 * 4096  # of one image
    max_steps: int = 4096  # ray-march steps (or slices) of one image, and its shadow steps
    max_source_bytes: int = 64 * 1024  # of one user GLSL file


class OutsideRoots(SceneError):
    """A scene that names a file outside the folders the service lets a job read."""


def plan_tasks(
    scene_path: Path,
    overrides: Sequence[str] = (),
    sweep: dict[str, Any] | None = None,
    limits: Limits = Limits(),
    roots: Sequence[Path] | None = None,
) -> list[dict[str, Any]]:
    """The tasks of a job: one per sweep point (or one), each {"name", "overrides"}, every
    point's scene checked against the schema and the service's `limits`, and (with `roots`)
    every file it would read, a user GLSL file's includes too, below one of `roots`. Raises
    SceneError naming the key at fault or the limit exceeded, OutsideRoots naming the file."""
    stem = scene_path.stem
    if not sweep:
        scene = load_scene(scene_path, overrides)
        _check_files(scene, "the scene", roots)
        _check_limits(scene, "the scene", limits)
        return [{"name": stem, "overrides": list(overrides)}]
    params = table_params(sweep, "sweep")
    size = sweep_size(params)
    if size > limits.max_tasks:
        raise SceneError([f"sweep: {size} points, over the service's limit of {limits.max_tasks} "
                          "renders in a job (VKVOL_SERVICE_MAX_TASKS)"])  # fmt: skip
    points = expand(scene_path, params, False, overrides, max_points=limits.max_tasks)
    for point in points:
        _check_files(point.scene, f"sweep point {point.index}", roots)
        _check_limits(point.scene, f"sweep point {point.index}", limits)
    return [
        {
            "name": f"{stem}-{point.index:04d}",
            "overrides": [*overrides, *(as_override(k, v) for k, v in point.values.items())],
        }
        for point in points
    ]


def _files(value: Any) -> Iterator[tuple[str, Path]]:
    """Every file a scene names, with its key."""
    if isinstance(value, BaseModel):
        for name in type(value).model_fields:
            for key, path in _files(getattr(value, name)):
                yield (f"{name}.{key}" if key else name), path
    elif isinstance(value, list | tuple):
        for item in value:
            yield from _files(item)
    elif isinstance(value, Path):
        yield "", value


def _check_files(scene: Scene, where: str, roots: Sequence[Path] | None) -> None:
    if roots is None:
        return
    allowed = [root.resolve() for root in roots]
    problems = []
    for key, path in _files(scene):
        named = [path]
        if key == "volume.source" and path.is_file():
            try:
                named = include_closure(path)
            except StageError as problem:
                raise SceneError([f"{where}: {key}: {problem}"]) from None
        for file in named:
            if not any(file.resolve().is_relative_to(root) for root in allowed):
                problems.append(f"{where}: {key}: {file} is outside the folders this "
                                "service lets a job read (its scene's folder, or a "
                                "--scene-root)")  # fmt: skip
    if problems:
        raise OutsideRoots(problems)


def _check_limits(scene: Scene, where: str, limits: Limits) -> None:
    problems = []
    pixels = scene.image.width * scene.image.height
    if pixels > limits.max_pixels:
        problems.append(f"{where}: image {scene.image.width} x {scene.image.height} = {pixels} "
                        f"pixels, over the service's limit of {limits.max_pixels} "
                        "(VKVOL_SERVICE_MAX_PIXELS)")  # fmt: skip
    steps = {"render.steps": scene.render.steps}
    if scene.lighting is not None:
        steps["lighting.shadow_steps"] = scene.lighting.shadow_steps
    for key, value in steps.items():
        if value > limits.max_steps:
            problems.append(f"{where}: {key} = {value}, over the service's limit of "
                            f"{limits.max_steps} (VKVOL_SERVICE_MAX_STEPS)")  # fmt: skip
    source = getattr(scene.volume, "source", None)
    if source is not None:
        size = Path(source).stat().st_size
        if size > limits.max_source_bytes:
            problems.append(f"{where}: volume.source {Path(source).name} is {size} bytes, over "
                            f"the service's limit of {limits.max_source_bytes} "
                            "(VKVOL_SERVICE_MAX_SOURCE_BYTES)")  # fmt: skip
    if problems:
        raise SceneError(problems)


# A running task asks this often whether its job was canceled (and extends its lease): a cancel
# stops the runner within about this long.
HEARTBEAT_S = 1.0


def _heartbeats(
    engine: Engine, claim: Claim, lease_s: float, stop: threading.Event, done: threading.Event
) -> None:
    """Extend the lease every HEARTBEAT_S (or a third of the lease, if shorter) until `done`;
    set `stop` when the job was canceled or the lease lost. A heartbeat the database refused
    (a restart, a busy timeout) is tried again at the next beat."""
    while not done.wait(min(HEARTBEAT_S, lease_s / 3)):
        try:
            answer = heartbeat(engine, claim.task_id, claim.attempt, lease_s)
        except Exception:
            _log.exception("heartbeat of task %s", claim.task_id)
            continue
        if answer != "ok":
            stop.set()
            return


def run_task(
    engine: Engine,
    claim: Claim,
    store: ArtifactStore,
    *,
    scene_path: Path,
    lease_s: float = 30.0,
    timeout_s: float = 600.0,
    runner: Path | None = None,
    device: str | None = None,
    queue: Queue | None = None,
    memory_limit: int | None = None,
    roots: Sequence[Path] | None = None,
) -> str:
    """Render a claimed task and record how it ended: "completed", "failed", "queued" (an
    infrastructure fault, retried after its backoff and announced again on `queue`),
    "canceled", or "lost" when the attempt no longer held the task when it tried to finish
    it. The runner may use `memory_limit` bytes (its data segment); over it, the task fails.
    With `roots`, every file the scene names must still lie below one of them."""
    work = Path(tempfile.mkdtemp(prefix=f"vkvol-task-{claim.task_id}-"))
    stop, done = threading.Event(), threading.Event()
    beats = threading.Thread(
        target=_heartbeats, args=(engine, claim, lease_s, stop, done), daemon=True
    )
    beats.start()
    try:
        state, result, error, fault = _render(engine, claim, store, scene_path, work, stop,
                                              lease_s, timeout_s, runner, device,
                                              memory_limit, roots)  # fmt: skip
    except Exception as problem:  # anything unforeseen is the machine's: the task is retried
        _log.exception("task %s, attempt %s", claim.task_id, claim.attempt)
        state, result = "queued", None
        error, fault = f"the worker failed: {type(problem).__name__}: {problem}", "prepare"
    finally:
        done.set()
        beats.join()
        shutil.rmtree(work, ignore_errors=True)
    if state == "queued" and claim.tries >= MAX_ATTEMPTS:
        state, error = "failed", f"{error} (try {claim.tries} of {MAX_ATTEMPTS})"
    delay = backoff_s(claim.tries) if state == "queued" else 0.0
    if not finish(engine, claim.task_id, claim.attempt, state, result=result, error=error,
                  fault=fault, backoff_s=delay):  # fmt: skip
        return "lost"
    if state == "queued" and queue is not None:
        queue.send([claim.task_id], delay_s=delay)
    if state == "completed":
        try:
            finalize(engine, claim.job_id, store)  # when this was the job's last task
        except Exception:  # the maintenance and the API's next read make it again
            _log.exception("the report and flipbook of job %s", claim.job_id)
    return state


def _render(
    engine: Engine,
    claim: Claim,
    store: ArtifactStore,
    scene_path: Path,
    work: Path,
    stop: threading.Event,
    lease_s: float,
    timeout_s: float,
    runner: Path | None,
    device: str | None,
    memory_limit: int | None,
    roots: Sequence[Path] | None,
) -> tuple[str, dict[str, Any] | None, str | None, str | None]:
    """How the render ended: its state, result, error and the kind of fault."""
    name, overrides = claim.spec["name"], claim.spec["overrides"]
    stager = Stager(work)
    try:
        scene = load_scene(scene_path, overrides)
        # Checked again: a file a scene names may have changed since the job was submitted.
        _check_files(scene, "the scene", roots)
        job = build_job(scene, name, stager, origin=str(scene_path), runner=runner,
                        assets_dir=work / ASSETS_DIR)  # fmt: skip
        job_path = write_job(job, work)
        runner_path = runner if runner is not None else find_runner()
        # Everything the images depend on: the job (every file named by content), the runner
        # binary and the device.
        key = sha256(canonical({"job": job_json(job), "runner": runner_digest(runner_path),
                                "device": device or ""}))  # fmt: skip
    except (SceneError, BakeError) as problem:
        problems = getattr(problem, "problems", None) or [str(problem)]
        return "failed", None, "\n".join(problems), "scene"
    except (StageError, OSError, RunnerNotFoundError) as problem:
        return "queued", None, f"cannot prepare the task's job: {problem}", "prepare"
    cached = cached_render(engine, key)
    if cached is not None:
        store.touch(cached)
        return "completed", {**cached, "cached": True}, None, None
    try:
        rendered = run_render(
            job_path, work / "out", runner=runner, device=device,
            progress=False, names=stager.original_names,
            timeout=timeout_s, kill_after=timeout_s + 10, stop=stop, memory_limit=memory_limit,
        )  # fmt: skip
    except RunnerStopped:
        return "canceled", None, "canceled while rendering", "canceled"
    except RunnerOutOfMemory as problem:
        # The same job needs the same memory: a retry would only fail again.
        return "failed", None, str(problem), "memory"
    except RunnerError as problem:
        message = f"{problem}\n{stager.original_names(problem.stderr).strip()}".strip()
        # A kill, a timeout or a signal may be the machine's fault: retried. Bad input (a scene,
        # a shader) and anything else the runner refused are not mended by a retry.
        if isinstance(problem, RunnerKilled):
            return "queued", None, message, "killed"
        if problem.exit_code == EXIT_TIMEOUT:
            return "queued", None, message, "timeout"
        if problem.exit_code > 128:
            return "queued", None, message, "crash"
        return "failed", None, message, "runner"
    # A job canceled while the runner finished leaves no artifact: asked once more before any
    # file is stored (finish refuses the result in any case).
    if stop.is_set() or heartbeat(engine, claim.task_id, claim.attempt, lease_s) != "ok":
        return "canceled", None, "canceled while rendering", "canceled"
    images = []
    for image in rendered.manifest.images:
        images.append(
            {
                "name": image.name,
                "exr": store.put(work / "out" / image.exr),
                "png": store.put(work / "out" / image.png),
                "gpu_ms": image.gpu_ms,
                "nonfinite_pixels": image.nonfinite_pixels,
            }
        )
    result = {"images": images, "manifest": store.put(rendered.manifest_path), "key": key}
    record_render(engine, key, result)
    return "completed", {**result, "cached": False}, None, None


def submit_job(
    engine: Engine,
    scene_path: Path,
    overrides: Sequence[str] = (),
    sweep: dict[str, Any] | None = None,
    *,
    priority: int = 0,
    idempotency_key: str | None = None,
    queue: Queue | None = None,
    limits: Limits = Limits(),
    outputs: Sequence[str] = OUTPUTS,
    roots: Sequence[Path] | None = None,
) -> tuple[str, bool]:
    """Plan a job (SceneError when its scene, overrides or sweep are wrong), submit it and
    announce its tasks on `queue`: its id, and whether it is new (an Idempotency-Key used
    before returns the job it made)."""
    tasks = plan_tasks(scene_path, overrides, sweep, limits, roots)
    spec = {"scene_path": str(scene_path.absolute()), "overrides": list(overrides),
            "sweep": sweep, "outputs": sorted(outputs),
            "roots": None if roots is None else [str(root) for root in roots]}  # fmt: skip
    job_id, made = submit(engine, spec, tasks, priority=priority,
                          idempotency_key=idempotency_key)  # fmt: skip
    if made and queue is not None:
        queue.send(queued_tasks(engine, job_id=job_id))
    return job_id, made
