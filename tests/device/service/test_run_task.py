"""The service's `run_task` and embedded workers on lavapipe, with a real SQLite store: a sweep
job renders each point once into the content-addressed store, with the pixels a direct `vkvol
render` gives; a shader error fails the job at once, naming the user's file and line; a job
canceled while its runner renders is stopped within a heartbeat and leaves no artifact; a bad
sweep is refused when the job is planned; a render over the runner's memory limit fails at once,
naming the limit."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import Engine
from sqlalchemy.orm import Session
from support.paths import DATA, SCENES
from support.runner import run_cli
from vkvol.files import read_rgba
from vkvol.scene import SceneError
from vkvol_service.artifacts import ArtifactStore
from vkvol_service.db import JobRow, open_database
from vkvol_service.store import cancel
from vkvol_service.tasks import MAX_TASKS, plan_tasks, submit_job
from vkvol_service.worker import Worker

SMALL = ["image.width=32", "image.height=32"]


@pytest.fixture
def engine(tmp_path: Path) -> Engine:
    return open_database(f"sqlite:///{tmp_path / 'service.db'}")


def wait_for(engine: Engine, job_id: str, states: set[str], seconds: float = 90) -> JobRow:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        with Session(engine) as session:
            job = session.get_one(JobRow, job_id)
            if job.state in states:
                session.expunge_all()
                return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} not {states} in {seconds} s")


def results(engine: Engine, job_id: str) -> list[tuple[str, int, dict | None, str | None]]:
    with Session(engine) as session:
        job = session.get_one(JobRow, job_id)
        return [(t.state, t.attempt, t.result, t.error) for t in job.tasks]


def test_a_sweep_job_renders_each_point_once_into_the_store(
    runner: Path, tmp_path: Path, engine: Engine
) -> None:
    store = ArtifactStore(tmp_path / "artifacts")
    scene = SCENES / "homogeneous-box.toml"
    sweep = {"volume.density": [1.0, 3.0]}
    job, made = submit_job(engine, scene, SMALL, sweep, idempotency_key="build-1")
    assert made
    worker = Worker(engine, store, threads=2, runner=runner).start()
    try:
        assert wait_for(engine, job, {"completed", "failed"}).state == "completed"
    finally:
        worker.stop()
    done = results(engine, job)
    assert [(state, attempt) for state, attempt, _, _ in done] == [("completed", 1)] * 2
    for (_, _, result, _), density in zip(done, sweep["volume.density"], strict=True):
        assert result is not None
        (image,) = result["images"]
        stored = store.path(image["exr"], ".exr")
        direct = tmp_path / f"direct-{density}"
        rendered = run_cli("render", scene, "--out", direct, *[f"--set={s}" for s in SMALL],
                           f"--set=volume.density={density}", runner=runner)  # fmt: skip
        assert rendered.returncode == 0, rendered.describe()
        expected = read_rgba(direct / "homogeneous-box.exr")
        assert np.array_equal(read_rgba(stored), expected)
    # Retried with the same key: the same job, nothing rendered again.
    again, made = submit_job(engine, scene, SMALL, sweep, idempotency_key="build-1")
    assert (again, made) == (job, False)


def test_a_shader_error_fails_the_job_at_once_naming_its_place(
    runner: Path, tmp_path: Path, engine: Engine
) -> None:
    case = tmp_path / "broken"
    shutil.copytree(DATA / "validate" / "cases" / "user-sphere", case)
    source = case / "soft_sphere.glsl"
    source.write_text(source.read_text().replace("float s = max(", "float s = maxx("))
    job, _ = submit_job(engine, case / "scene.toml", SMALL)
    worker = Worker(engine, ArtifactStore(tmp_path / "artifacts"), runner=runner).start()
    try:
        failed = wait_for(engine, job, {"completed", "failed"})
    finally:
        worker.stop()
    assert failed.state == "failed"
    ((state, attempt, result, error),) = results(engine, job)
    assert (state, attempt, result) == ("failed", 1, None)  # no retry for bad input
    assert error is not None and f"{source}:5: 'maxx'" in error, error
    assert failed.error is not None and failed.error.startswith("task 0: ")


def test_a_job_canceled_while_rendering_stops_and_leaves_nothing(
    runner: Path, tmp_path: Path, engine: Engine
) -> None:
    scene = DATA / "validate" / "expect_fail" / "slow_loop.expect_fail" / "scene.toml"
    store = ArtifactStore(tmp_path / "artifacts")
    job, _ = submit_job(engine, scene)
    worker = Worker(engine, store, lease_s=1.5, runner=runner).start()
    try:
        wait_for(engine, job, {"active"}, seconds=30)
        time.sleep(1.0)  # the runner is rendering
        started = time.monotonic()
        assert cancel(engine, job) == "cancel-requested"
        assert wait_for(engine, job, {"canceled"}, seconds=20).state == "canceled"
        assert time.monotonic() - started < 5  # within a heartbeat or two, not the render
    finally:
        worker.stop()
    ((state, _, result, error),) = results(engine, job)
    assert (state, result, error) == ("canceled", None, "canceled while rendering")
    assert not store.root.exists() or not any(store.root.rglob("*.exr"))


def test_a_bad_sweep_is_refused_when_the_job_is_planned() -> None:
    scene = SCENES / "homogeneous-box.toml"
    with pytest.raises(SceneError, match="volume.densty"):
        plan_tasks(scene, SMALL, {"volume.densty": [1.0]})
    with pytest.raises(SceneError, match=f"over the service.s limit of {MAX_TASKS} renders"):
        plan_tasks(scene, SMALL, {"volume.density": "0.1:10:1001"})
    assert [t["name"] for t in plan_tasks(scene, SMALL, {"render.steps": [8, 16]})] == [
        "homogeneous-box-0000", "homogeneous-box-0001",
    ]  # fmt: skip


def test_a_task_rendered_before_is_not_rendered_again(
    runner: Path, tmp_path: Path, engine: Engine
) -> None:
    """Two jobs of the same scene (no Idempotency-Key: two jobs): the second's task has the
    first's content key and takes its result without a render."""
    store = ArtifactStore(tmp_path / "artifacts")
    scene = SCENES / "homogeneous-box.toml"
    first, _ = submit_job(engine, scene, SMALL)
    second, _ = submit_job(engine, scene, SMALL)
    other, _ = submit_job(engine, scene, [*SMALL, "volume.density=5.0"])
    worker = Worker(engine, store, runner=runner).start()
    try:
        for job in (first, second, other):
            assert wait_for(engine, job, {"completed", "failed"}).state == "completed"
    finally:
        worker.stop()
    ((_, _, made, _),) = results(engine, first)
    ((_, _, reused, _),) = results(engine, second)
    ((_, _, changed, _),) = results(engine, other)
    assert made is not None and reused is not None and changed is not None
    assert (made["cached"], reused["cached"], changed["cached"]) == (False, True, False)
    assert reused["images"] == made["images"] and reused["key"] == made["key"]
    assert changed["key"] != made["key"]
    assert changed["images"][0]["exr"] != made["images"][0]["exr"]


def test_a_render_over_the_memory_limit_fails_naming_it(
    runner: Path, tmp_path: Path, engine: Engine
) -> None:
    """A 4096 x 4096 image needs about 1.5 GiB (measured); under a 512 MiB limit its task fails
    at its first attempt (a retry would need the same memory), its fault "memory"."""
    store = ArtifactStore(tmp_path / "artifacts")
    scene = SCENES / "homogeneous-box.toml"
    job, _ = submit_job(engine, scene, ["image.width=4096", "image.height=4096"])
    worker = Worker(engine, store, lease_s=30.0, runner=runner, memory_limit=512 << 20).start()
    try:
        done = wait_for(engine, job, {"completed", "failed"}, seconds=60)
    finally:
        worker.stop()
    assert done.state == "failed"
    with Session(engine) as session:
        (task,) = session.get_one(JobRow, job).tasks
        assert (task.attempt, task.fault) == (1, "memory")
        assert "the runner went over its memory limit of 512 MiB" in (task.error or "")
