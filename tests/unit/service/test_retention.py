"""`prune` on a real SQLite database and artifact store, with small fake artifacts: the age limit
deletes only old finished jobs, their renders and their unshared files; a file a kept job shares
(through the render cache, or by content) stays; queued, active and cancel-requested jobs are
never deleted; the size limit deletes the oldest finished jobs first until the store fits; the
grace keeps fresh files (and the temporaries of atomic writes) and fresh renders; nothing
outside the store's root is touched; a job changed since it was chosen stays."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import Engine, func, select, update
from sqlalchemy.orm import Session
from vkvol_service.artifacts import ArtifactStore
from vkvol_service.db import JobRow, RenderRow, TaskRow, open_database
from vkvol_service.retention import Pruned, _delete_job, prune
from vkvol_service.store import cancel, claim, finish, record_render, submit

HOUR, DAY = 3600.0, 86400.0
# Ahead of the clock, so that the renders `record_render` stamps with time.time() are days old.
NOW = time.time() + 30 * DAY
LEASE = 60.0
SIZE = 1000  # bytes of each fake artifact


@pytest.fixture
def engine(tmp_path: Path) -> Engine:
    return open_database(f"sqlite:///{tmp_path / 'db'}")


@pytest.fixture
def store(tmp_path: Path) -> ArtifactStore:
    return ArtifactStore(tmp_path / "artifacts")


def artifact(store: ArtifactStore, content: str, suffix: str, age: float = 2 * HOUR) -> str:
    """A SIZE-byte file of `content` put into the store, last changed `age` before NOW."""
    source = store.root.parent / "sources" / f"{content}{suffix}"
    source.parent.mkdir(parents=True, exist_ok=True)
    source.write_bytes(content.encode().ljust(SIZE, b"."))
    digest = store.put(source)
    os.utime(store.path(digest, suffix), (NOW - age, NOW - age))
    return digest


def rendered(store: ArtifactStore, name: str, *, png: str | None = None) -> dict[str, Any]:
    """A render's result of three fake files (the PNG's content shared when `png` names it)."""
    image = {"name": name, "exr": artifact(store, f"{name}-exr", ".exr"),
             "png": artifact(store, png or f"{name}-png", ".png"), "gpu_ms": 1.0,
             "nonfinite_pixels": 0}  # fmt: skip
    manifest = artifact(store, f"{name}-manifest", ".json")
    return {"images": [image], "manifest": manifest, "key": f"{name:0>64}"}


def finished_job(engine: Engine, results: list[dict[str, Any] | None], at: float) -> str:
    """A job of one task per result, each completed at `at` (failed where the result is
    None)."""
    job, _ = submit(engine, {}, [{"i": i} for i in range(len(results))], now=at)
    for result in results:
        task = claim(engine, "w", LEASE, now=at)
        assert task is not None and task.job_id == job
        ended = "completed" if result is not None else "failed"
        assert finish(engine, task.task_id, task.attempt, ended, result=result, now=at)
    return job


def render_and_record(
    engine: Engine, store: ArtifactStore, name: str, at: float
) -> tuple[str, dict[str, Any]]:
    """A job that rendered `name` at `at` (its render recorded in the cache), and the result."""
    result = rendered(store, name)
    record_render(engine, result["key"], result)
    return finished_job(engine, [{**result, "cached": False}], at), result


def jobs(engine: Engine) -> set[str]:
    with Session(engine) as session:
        return set(session.scalars(select(JobRow.id)))


def render_keys(engine: Engine) -> set[str]:
    with Session(engine) as session:
        return set(session.scalars(select(RenderRow.key)))


def files_of(store: ArtifactStore, result: dict[str, Any]) -> list[Path]:
    (image,) = result["images"]
    return [store.path(image["exr"], ".exr"), store.path(image["png"], ".png"),
            store.path(result["manifest"], ".json")]  # fmt: skip


def test_the_age_limit_deletes_old_finished_jobs_and_their_unshared_files(
    engine: Engine, store: ArtifactStore
) -> None:
    old, old_result = render_and_record(engine, store, "old", NOW - 10 * DAY)
    failed = finished_job(engine, [None], NOW - 9 * DAY)
    canceled, _ = submit(engine, {}, [{"i": 0}], now=NOW - 8 * DAY)
    assert cancel(engine, canceled, now=NOW - 8 * DAY) == "canceled"
    recent, recent_result = render_and_record(engine, store, "recent", NOW - DAY)
    pruned = prune(engine, store, max_age_s=7 * DAY, now=NOW)
    assert pruned == Pruned(jobs_deleted=3, renders_deleted=1, files_deleted=3,
                            bytes_freed=3 * SIZE, bytes_kept=3 * SIZE)  # fmt: skip
    assert jobs(engine) == {recent} and {old, failed, canceled}.isdisjoint(jobs(engine))
    with Session(engine) as session:
        assert session.scalar(select(func.count()).select_from(TaskRow)) == 1
    assert render_keys(engine) == {recent_result["key"]}
    assert not any(path.exists() for path in files_of(store, old_result))
    assert all(path.is_file() for path in files_of(store, recent_result))


def test_a_file_a_kept_job_shares_stays(engine: Engine, store: ArtifactStore) -> None:
    """The old job's render is reused by a recent job (a cached result carries its key), and
    another old job's PNG has the same bytes as a recent one's."""
    old, shared = render_and_record(engine, store, "shared", NOW - 10 * DAY)
    reuser = finished_job(engine, [{**shared, "cached": True}], NOW - DAY)
    lookalike = rendered(store, "lookalike", png="same-png")
    finished_job(engine, [{**lookalike, "cached": False}], NOW - 10 * DAY)
    kept = rendered(store, "kept", png="same-png")
    keeper = finished_job(engine, [{**kept, "cached": False}], NOW - DAY)
    pruned = prune(engine, store, max_age_s=7 * DAY, now=NOW)
    assert jobs(engine) == {reuser, keeper}
    assert render_keys(engine) == {shared["key"]}
    assert all(path.is_file() for path in files_of(store, shared) + files_of(store, kept))
    # Of the lookalike, its EXR and manifest go; its PNG is the kept job's.
    gone = files_of(store, lookalike)
    assert [path.exists() for path in gone] == [False, True, False]
    assert (pruned.jobs_deleted, pruned.renders_deleted, pruned.files_deleted) == (2, 0, 2)


def test_jobs_not_finished_are_never_deleted(engine: Engine, store: ArtifactStore) -> None:
    long_ago = NOW - 100 * DAY
    done, _ = render_and_record(engine, store, "done", long_ago)
    active, _ = submit(engine, {}, [{"i": 0}], now=long_ago)
    assert claim(engine, "w", LEASE, now=long_ago) is not None
    stopping, _ = submit(engine, {}, [{"i": 0}], now=long_ago)
    assert claim(engine, "w", LEASE, now=long_ago) is not None
    assert cancel(engine, stopping, now=long_ago) == "cancel-requested"
    queued, _ = submit(engine, {}, [{"i": 0}], now=long_ago)
    # A worker of the active job stored its files a minute ago and has not recorded them yet.
    fresh = [artifact(store, "active", suffix, age=60) for suffix in (".exr", ".png")]
    pruned = prune(engine, store, max_age_s=0, max_bytes=0, now=NOW)
    assert jobs(engine) == {active, stopping, queued} and done not in jobs(engine)
    assert pruned.jobs_deleted == 1 and pruned.bytes_kept == 2 * SIZE
    assert store.path(fresh[0], ".exr").is_file() and store.path(fresh[1], ".png").is_file()


def test_the_size_limit_deletes_the_oldest_first_until_the_store_fits(
    engine: Engine, store: ArtifactStore
) -> None:
    """Three jobs of 3 * SIZE bytes each; the one made first finished last."""
    last, last_result = render_and_record(engine, store, "last", NOW - 1 * DAY)
    first, first_result = render_and_record(engine, store, "first", NOW - 3 * DAY)
    second, second_result = render_and_record(engine, store, "second", NOW - 2 * DAY)
    pruned = prune(engine, store, max_bytes=5 * SIZE, now=NOW)
    assert jobs(engine) == {last}
    assert pruned == Pruned(jobs_deleted=2, renders_deleted=2, files_deleted=6,
                            bytes_freed=6 * SIZE, bytes_kept=3 * SIZE)  # fmt: skip
    assert not any(
        p.exists() for p in files_of(store, first_result) + files_of(store, second_result)
    )
    assert all(path.is_file() for path in files_of(store, last_result))
    # Within the limit already: nothing more goes.
    assert prune(engine, store, max_bytes=3 * SIZE, now=NOW).jobs_deleted == 0
    assert jobs(engine) == {last}


def test_the_size_limit_goes_past_a_job_whose_files_are_shared(
    engine: Engine, store: ArtifactStore
) -> None:
    """Deleting the oldest job frees nothing (a recent job reuses its render), so the next
    oldest goes too."""
    shared_job, shared = render_and_record(engine, store, "shared", NOW - 3 * DAY)
    middle, _ = render_and_record(engine, store, "middle", NOW - 2 * DAY)
    reuser = finished_job(engine, [{**shared, "cached": True}], NOW - DAY)
    pruned = prune(engine, store, max_bytes=4 * SIZE, now=NOW)
    assert jobs(engine) == {reuser}
    assert (pruned.files_deleted, pruned.bytes_kept) == (3, 3 * SIZE)
    assert all(path.is_file() for path in files_of(store, shared))


def test_fresh_files_count_toward_the_size_limit(engine: Engine, store: ArtifactStore) -> None:
    """They cannot go, so the store fits only once both jobs are gone."""
    render_and_record(engine, store, "first", NOW - 2 * DAY)
    render_and_record(engine, store, "second", NOW - DAY)
    fresh = artifact(store, "fresh", ".exr", age=60)
    pruned = prune(engine, store, max_bytes=3 * SIZE + SIZE // 2, now=NOW)
    assert jobs(engine) == set() and pruned.bytes_kept == SIZE
    assert store.path(fresh, ".exr").is_file()


def test_the_size_limit_stops_when_no_finished_job_is_left(
    engine: Engine, store: ArtifactStore
) -> None:
    done, _ = render_and_record(engine, store, "done", NOW - DAY)
    queued, _ = submit(engine, {}, [{"i": 0}], now=NOW - DAY)
    fresh = artifact(store, "fresh", ".exr", age=60)
    pruned = prune(engine, store, max_bytes=0, now=NOW)
    assert jobs(engine) == {queued} and pruned.jobs_deleted == 1
    assert pruned.bytes_kept == SIZE and store.path(fresh, ".exr").is_file()


def test_the_grace_keeps_fresh_files_and_renders(engine: Engine, store: ArtifactStore) -> None:
    fresh = store.path(artifact(store, "fresh", ".exr", age=10 * 60), ".exr")
    stale = store.path(artifact(store, "stale", ".exr", age=2 * HOUR), ".exr")
    # The temporary of an atomic write in progress, and one a crashed worker left behind.
    writing = fresh.with_name(f".{fresh.stem}.0123456789ab.tmp.exr")
    writing.write_bytes(b"half")
    os.utime(writing, (NOW - 1, NOW - 1))
    left = stale.with_name(f".{stale.stem}.ba9876543210.tmp.exr")
    left.write_bytes(b"half")
    os.utime(left, (NOW - 2 * HOUR, NOW - 2 * HOUR))
    # Renders no task carries: one recorded a minute ago (its task not finished yet), one an
    # hour and more ago (its task canceled before it could finish).
    recording, abandoned = rendered(store, "recording"), rendered(store, "abandoned")
    record_render(engine, recording["key"], recording)
    record_render(engine, abandoned["key"], abandoned)
    with Session(engine) as session, session.begin():
        session.execute(update(RenderRow).where(RenderRow.key == recording["key"])
                        .values(created_at=NOW - 60))  # fmt: skip
    pruned = prune(engine, store, now=NOW)
    assert fresh.is_file() and writing.is_file()
    assert not stale.exists() and not left.exists()
    assert render_keys(engine) == {recording["key"]}
    assert all(path.is_file() for path in files_of(store, recording))
    assert not any(path.exists() for path in files_of(store, abandoned))
    assert (pruned.jobs_deleted, pruned.renders_deleted, pruned.files_deleted) == (0, 1, 5)


def test_nothing_outside_the_root_is_touched(
    engine: Engine, store: ArtifactStore, tmp_path: Path
) -> None:
    old, result = render_and_record(engine, store, "old", NOW - 10 * DAY)
    outside = tmp_path / "outside"
    outside.mkdir()
    # Named as artifacts are, and old: a file beside the root, one a link in the root points
    # to, and a folder a link in the root points to.
    digest = "ab" + "0" * 62
    beside = tmp_path / "artifacts-old" / digest[:2] / f"{digest}.exr"
    beside.parent.mkdir(parents=True)
    target = outside / f"{digest}.exr"
    for path in (beside, target, outside / "ab" / f"{digest}.png"):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"not the store's")
        os.utime(path, (NOW - 10 * DAY, NOW - 10 * DAY))
    link = store.root / digest[:2] / f"{digest}.exr"
    link.parent.mkdir(parents=True, exist_ok=True)
    link.symlink_to(target)
    folder_link = store.root / "cd"
    folder_link.symlink_to(outside / "ab", target_is_directory=True)
    pruned = prune(engine, store, max_age_s=0, now=NOW)
    assert pruned.jobs_deleted == 1 and pruned.files_deleted == 3
    assert not any(path.exists() for path in files_of(store, result))
    assert beside.is_file() and target.is_file() and (outside / "ab" / f"{digest}.png").is_file()
    assert link.is_symlink() and folder_link.is_symlink()


def test_a_job_changed_since_it_was_chosen_stays(engine: Engine, store: ArtifactStore) -> None:
    job = finished_job(engine, [None], NOW - 10 * DAY)
    assert not _delete_job(engine, job, NOW - 11 * DAY)  # retried and failed again since
    assert jobs(engine) == {job}
    assert _delete_job(engine, job, NOW - 10 * DAY)
    assert jobs(engine) == set()


def test_a_kept_jobs_report_and_flipbook_stay(engine: Engine, store: ArtifactStore) -> None:
    """A job's own artifacts (named SHA.json and SHA.png) are references like its tasks'."""
    job, result = render_and_record(engine, store, "kept", NOW - HOUR)
    report, flipbook = artifact(store, "report", ".json"), artifact(store, "sheet", ".png")
    with Session(engine) as session, session.begin():
        session.execute(update(JobRow).where(JobRow.id == job).values(
            artifacts={"report": f"{report}.json", "flipbook": f"{flipbook}.png"}))  # fmt: skip
    orphan = artifact(store, "orphan", ".png")
    prune(engine, store, max_age_s=DAY, now=NOW)
    assert jobs(engine) == {job}
    assert store.path(report, ".json").is_file() and store.path(flipbook, ".png").is_file()
    assert not store.path(orphan, ".png").exists()
