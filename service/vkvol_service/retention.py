"""Retention: `prune` deletes finished jobs past an age or a store size, then the renders and
artifact files nothing refers to any more.

- Only a job in a final state (completed, failed, canceled) is ever deleted, with its tasks.
  `max_age_s` deletes those last changed more than that long ago; `max_bytes` then deletes the
  oldest remaining ones (by `updated_at`) until the artifact store would be at most that size,
  or none is left.
- A render of the cache (`RenderRow`) is deleted once no remaining task's result carries its
  key (a cached task result carries the key of the render it reused), unless it was recorded
  within `grace_s` (its task may not have finished yet).
- An artifact file is deleted once neither a remaining task's result nor a remaining render
  names its SHA-256. Every SHA-256 anywhere in a result counts, so a field added later keeps
  its files. A file changed within `grace_s` is kept whatever refers to it: a worker may have
  stored it and not yet recorded it, or be writing it (the temporary of an atomic write). Only
  regular files under the store's root are looked at: links are neither followed nor deleted.
  With neither limit, only the renders and files nothing refers to go.

The API and the workers write while this runs, so each job is deleted in its own short
transaction, and only if it is still finished and unchanged since it was chosen (a retry keeps
it); a render is deleted only where no task refers to its key at that moment; references are
read after the deletions, and a file's time is read again just before it goes. A worker makes
the files it is about to refer to fresh (`ArtifactStore.put` of a file already there, and
`ArtifactStore.touch` of a cached render's), so the grace covers them; what stays open is the
instant between a worker reading a cached render and touching its files.

`keep_pruning` runs `prune` in the API's process every `every_s` while the service runs."""

from __future__ import annotations

import logging
import os
import re
import stat
import threading
import time
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, delete, exists, select, update
from sqlalchemy.orm import Session

from .artifacts import ArtifactStore
from .db import JobRow, RenderRow, TaskRow
from .states import ENDED

__all__ = ["Pruned", "keep_pruning", "prune"]

_log = logging.getLogger(__name__)

# The job states no worker acts on: a job leaves them only when it is retried.

# A SHA-256 as the artifact store names files by it (and as a render's key is one).
# A SHA-256, alone (a task's result) or as an artifact's file name (a job's own artifacts).
_SHA256 = re.compile(r"([0-9a-f]{64})(?:\.[a-z0-9]+)?")


@dataclass(frozen=True)
class Pruned:
    """What a prune deleted, and the bytes left of the files the store held when it began."""

    jobs_deleted: int
    renders_deleted: int
    files_deleted: int
    bytes_freed: int
    bytes_kept: int


@dataclass(frozen=True)
class _File:
    path: Path
    digest: str | None  # the SHA-256 it is stored under; None for a file not named by one
    size: int
    mtime: float


def _digests(value: Any) -> set[str]:
    """Every SHA-256 in a result, wherever it is."""
    if isinstance(value, str):
        found = _SHA256.fullmatch(value)
        return {found.group(1)} if found else set()
    if isinstance(value, dict):
        value = list(value.values())
    if isinstance(value, list):
        return set().union(*(_digests(item) for item in value))
    return set()


def _key(result: dict[str, Any] | None) -> str | None:
    key = (result or {}).get("key")
    return key if isinstance(key, str) else None


def _mtime(path: Path) -> float | None:
    """A regular file's modification time; None for anything else, or nothing."""
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return None
    return info.st_mtime if stat.S_ISREG(info.st_mode) else None


def _files(store: ArtifactStore) -> Iterator[_File]:
    """The regular files under the store's root (`ROOT/ab/abcdef....exr`), links not followed."""
    root = store.root
    for folder, _dirs, names in os.walk(root):  # followlinks=False: never out of the root
        for name in names:
            path = Path(folder) / name
            try:
                info = os.lstat(path)
            except FileNotFoundError:
                continue
            if not stat.S_ISREG(info.st_mode):
                continue
            stem = name.split(".", 1)[0]
            named = _SHA256.fullmatch(stem) is not None and path.parent == root / stem[:2]
            yield _File(path, stem if named else None, info.st_size, info.st_mtime)


def _doomed(
    engine: Engine,
    files: list[_File],
    max_age_s: float | None,
    max_bytes: int | None,
    deletable: set[Path],
    now: float,
    recorded_before: float,
) -> list[tuple[str, float]]:
    """The finished jobs to delete, oldest first, each with the `updated_at` it was chosen at:
    those past the age, then the oldest others until the store's projected size is within
    `max_bytes`. The projection counts references (task results, and renders) and frees a
    `deletable` file when its digest's count reaches 0; deleting a job drops its results and
    the renders (recorded before `recorded_before`) whose keys only it carried."""
    with Session(engine) as session:
        finished = session.execute(
            select(JobRow.id, JobRow.updated_at)
            .where(JobRow.state.in_(ENDED))
            .order_by(JobRow.updated_at, JobRow.id)
        ).all()
        results = session.execute(
            select(TaskRow.job_id, TaskRow.result).where(TaskRow.result.is_not(None))
        ).all()
        # A job's own artifacts (its report and flipbook) count as one more result of it.
        results += session.execute(
            select(JobRow.id, JobRow.artifacts).where(JobRow.artifacts.is_not(None))
        ).all()
        rows = session.execute(select(RenderRow.key, RenderRow.result, RenderRow.created_at))
        renders = {key: (result, created_at < recorded_before) for key, result, created_at in rows}
    by_job: dict[str, list[dict[str, Any]]] = {}
    for job_id, result in results:
        by_job.setdefault(job_id, []).append(result)
    keys = Counter(key for _, result in results if (key := _key(result)) is not None)
    references: Counter[str] = Counter()
    for _, result in results:
        references.update(_digests(result))
    for result, _old in renders.values():
        references.update(_digests(result))
    freeable: Counter[str] = Counter()  # bytes of deletable files, by digest
    for file in files:
        if file.digest is not None and file.path in deletable:
            freeable[file.digest] += file.size
    projected = sum(file.size for file in files)
    projected -= sum(
        f.size for f in files if f.path in deletable and not references[f.digest or ""]
    )

    def drop(digests: Iterable[str]) -> None:
        nonlocal projected
        for digest in digests:
            references[digest] -= 1
            if references[digest] == 0:
                projected -= freeable[digest]

    def delete_job(job_id: str) -> None:
        for result in by_job.get(job_id, []):
            drop(_digests(result))
            key = _key(result)
            if key is not None:
                keys[key] -= 1
                render, old = renders.get(key, (None, False))
                if keys[key] == 0 and old:
                    drop(_digests(render))

    chosen: list[tuple[str, float]] = []
    for job_id, updated_at in finished:  # oldest first: those past the age come first
        past_age = max_age_s is not None and updated_at < now - max_age_s
        over_size = max_bytes is not None and projected > max_bytes
        if not (past_age or over_size):
            break
        chosen.append((job_id, updated_at))
        delete_job(job_id)
    return chosen


def _delete_job(engine: Engine, job_id: str, updated_at: float) -> bool:
    """Delete a job and its tasks if it is still finished and unchanged since it was chosen."""
    with Session(engine) as session, session.begin():
        # A write that takes the job (SQLite's write lock, PostgreSQL's row lock) and checks in
        # the same statement that it is as it was chosen: a job retried meanwhile stays.
        held = session.execute(
            update(JobRow)
            .where(JobRow.id == job_id, JobRow.state.in_(ENDED),
                   JobRow.updated_at == updated_at)
            .values(updated_at=updated_at)
        )  # fmt: skip
        if held.rowcount != 1:
            return False
        session.execute(delete(TaskRow).where(TaskRow.job_id == job_id))
        session.execute(delete(JobRow).where(JobRow.id == job_id))
        return True


def _delete_unused_renders(engine: Engine, recorded_before: float) -> int:
    """Delete each render recorded before `recorded_before` whose key no task's result
    carries; how many."""
    with Session(engine) as session:
        results = session.scalars(select(TaskRow.result).where(TaskRow.result.is_not(None)))
        used = {key for result in results if (key := _key(result)) is not None}
        old = session.scalars(select(RenderRow.key).where(RenderRow.created_at < recorded_before))
        unused = [key for key in old if key not in used]
    deleted = 0
    for key in unused:
        with Session(engine) as session, session.begin():
            # Checked again in the statement: a task that reused the render meanwhile keeps it.
            carried = exists().where(TaskRow.result["key"].as_string() == key)
            gone = session.execute(delete(RenderRow).where(RenderRow.key == key, ~carried))
            deleted += gone.rowcount
    return deleted


def _referenced(engine: Engine) -> set[str]:
    """The digests the remaining task results, jobs' own artifacts and renders name."""
    with Session(engine) as session:
        results = session.scalars(select(TaskRow.result).where(TaskRow.result.is_not(None)))
        digests = set().union(*(_digests(result) for result in results))
        own = session.scalars(select(JobRow.artifacts).where(JobRow.artifacts.is_not(None)))
        digests = digests.union(*(_digests(artifacts) for artifacts in own))
        renders = session.scalars(select(RenderRow.result))
        return digests.union(*(_digests(result) for result in renders))


def keep_pruning(
    engine: Engine,
    store: ArtifactStore,
    stop: threading.Event,
    *,
    max_age_s: float | None,
    max_bytes: int | None,
    grace_s: float = 3600.0,
    every_s: float = 600.0,
) -> None:
    """`prune` now and every `every_s` until `stop` is set; a failed pass (a deadlock with a
    concurrent retry, a database restart) is logged and the next one tries again."""
    while True:
        try:
            pruned = prune(engine, store, max_age_s=max_age_s, max_bytes=max_bytes,
                           grace_s=grace_s)  # fmt: skip
            if pruned.jobs_deleted or pruned.files_deleted:
                _log.info("retention: %s", pruned)
        except Exception:  # a periodic pass: the next one tries again
            _log.exception("retention: the pass failed")
        if stop.wait(every_s):
            return


def prune(
    engine: Engine,
    store: ArtifactStore,
    *,
    max_age_s: float | None = None,
    max_bytes: int | None = None,
    grace_s: float = 3600.0,
    now: float | None = None,
) -> Pruned:
    """Delete finished jobs past `max_age_s`, then the oldest others until the store holds at
    most `max_bytes`, then the renders and files nothing refers to (files older than
    `grace_s` only). What was deleted and what the store holds after."""
    now = time.time() if now is None else now
    files = list(_files(store))
    deletable = {file.path for file in files if file.mtime <= now - grace_s}
    jobs = 0
    doomed = _doomed(engine, files, max_age_s, max_bytes, deletable, now, now - grace_s)
    for job_id, updated_at in doomed:
        if _delete_job(engine, job_id, updated_at):
            jobs += 1
    renders = _delete_unused_renders(engine, now - grace_s)
    referenced = _referenced(engine)
    deleted = freed = kept = 0
    for file in files:
        if file.path in deletable and file.digest not in referenced:
            mtime = _mtime(file.path)  # stored again since the scan: fresh, and kept
            if mtime is None:
                continue
            if mtime <= now - grace_s:
                file.path.unlink(missing_ok=True)
                deleted += 1
                freed += file.size
                continue
        kept += file.size
    return Pruned(jobs, renders, deleted, freed, kept)
