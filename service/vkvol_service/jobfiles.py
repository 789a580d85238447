"""A completed job's own artifacts, made once from its tasks' results:

- the report (`report.json`): the job's scene, overrides and sweep, and per point its
  overrides, its GPU time, its count of NaN/Inf pixels and its images by content;
- the flipbook (`flipbook.exr` and `flipbook.png`): every point's image in one atlas, in point
  order, the sweep tool's layout (`vkvol.report.flipbook.atlas`: rows from the top left,
  ceil(sqrt(N)) columns; the EXR the frames' float pixels exactly, the PNG 8-bit sRGB with
  straight alpha), each frame's cell and uv in the report. None when the frames differ in size
  or the atlas would be over MAX_SHEET pixels on a side (the report says why).

Each is made when the job's `outputs` ask for it.

`finalize` is called by whichever worker completed the job's last task, and again by any
worker's maintenance for a completed job that has none yet (a worker lost in between): the
files are content-addressed and the database update is conditional, so doing it twice is
harmless."""

from __future__ import annotations

import json
import math
import tempfile
import threading
from pathlib import Path
from typing import Any

from PIL import Image
from sqlalchemy import Engine, select, update
from sqlalchemy.orm import Session
from vkvol.files import read_rgba, write_rgba
from vkvol.report.flipbook import atlas, straight_srgb8

from .artifacts import ArtifactStore
from .db import JobRow

__all__ = ["finalize", "pending_jobs"]

REPORT_VERSION = 1
MAX_SHEET = 8192


def pending_jobs(engine: Engine) -> list[str]:
    """Completed jobs without their own artifacts yet."""
    with Session(engine) as session:
        query = select(JobRow.id).where(JobRow.state == "completed", JobRow.artifacts.is_(None))
        return list(session.scalars(query))


# One job's files are made at a time in a process: readers of a job that completed a moment ago
# wait for the one making them rather than each making a sheet of their own.
_making = threading.Lock()


def finalize(engine: Engine, job_id: str, store: ArtifactStore) -> dict[str, str] | None:
    """Make a completed job's report and flipbook: their artifact names, or None when the job is
    not completed."""
    with _making:
        return _finalize(engine, job_id, store)


def _finalize(engine: Engine, job_id: str, store: ArtifactStore) -> dict[str, str] | None:
    with Session(engine) as session:
        job = session.get(JobRow, job_id)
        if job is None or job.state != "completed":
            return None
        if job.artifacts is not None:
            return dict(job.artifacts)
        spec = dict(job.spec)
        tasks = [(t.index, t.spec, dict(t.result or {})) for t in job.tasks]
    with tempfile.TemporaryDirectory(prefix="vkvol-job-") as folder:
        work = Path(folder)
        outputs = spec.get("outputs", ["report", "flipbook"])
        frames = [(image["name"], store.path(image["exr"], ".exr"))
                  for _, _, result in tasks for image in result.get("images", [])]  # fmt: skip
        layout = _flipbook(frames, work) if "flipbook" in outputs and frames else None
        report = {
            "version": REPORT_VERSION,
            "job": job_id,
            "scene": Path(spec["scene_path"]).name,
            "overrides": spec.get("overrides", []),
            "sweep": spec.get("sweep"),
            "flipbook": layout,
            "points": [
                {
                    "index": index,
                    "name": task["name"],
                    "overrides": task["overrides"],
                    "cached": result.get("cached", False),
                    "images": [
                        {
                            key: image[key]
                            for key in ("name", "exr", "png", "gpu_ms", "nonfinite_pixels")
                            if key in image
                        }
                        for image in result.get("images", [])
                    ],  # fmt: skip
                }
                for index, task, result in tasks
            ],
        }
        made = {}
        if "report" in outputs:
            text = json.dumps(report, indent=2) + "\n"
            (work / "report.json").write_text(text, encoding="utf-8")
            made["report"] = f"{store.put(work / 'report.json')}.json"
        if layout is not None and "cells" in layout:
            made["flipbook"] = f"{store.put(work / 'flipbook.png')}.png"
            made["flipbook_exr"] = f"{store.put(work / 'flipbook.exr')}.exr"
    with Session(engine) as session, session.begin():
        session.execute(
            update(JobRow)
            .where(JobRow.id == job_id, JobRow.artifacts.is_(None))
            .values(artifacts=made)
        )
    return made


def _flipbook(frames: list[tuple[str, Path]], work: Path) -> dict[str, Any]:
    """Write WORK/flipbook.exr and .png from the frames (name, EXR): the atlas's layout, with
    each frame's cell; or why there is none."""
    missing = [name for name, path in frames if not path.is_file()]
    if missing:  # removed from the store (retention with a grace shorter than a task's writes)
        return {"none": f"{len(missing)} frame(s) missing from the artifact store: "
                        + ", ".join(missing[:5])}  # fmt: skip
    try:
        first = read_rgba(frames[0][1])  # its size bounds the atlas before the others are read
    except (OSError, RuntimeError) as problem:
        return {"none": f"{frames[0][0]}: cannot read its EXR: {problem}"}
    height, width = first.shape[:2]
    columns = math.ceil(math.sqrt(len(frames)))
    rows = math.ceil(len(frames) / columns)
    if max(columns * width, rows * height) > MAX_SHEET:
        return {"none": f"{len(frames)} frames of {width}x{height} would make an atlas over "
                        f"{MAX_SHEET} pixels a side (MAX_SHEET)"}  # fmt: skip
    try:
        images = [first, *(read_rgba(path) for _, path in frames[1:])]
        sheet = atlas(images, [name for name, _ in frames])
    except (ValueError, OSError, RuntimeError) as problem:  # a frame removed meanwhile, too
        return {"none": str(problem)}
    write_rgba(work / "flipbook.exr", sheet.pixels)
    Image.fromarray(straight_srgb8(sheet.pixels), "RGBA").save(work / "flipbook.png")
    cells = [{"name": name, **sheet.cell(n)} for n, (name, _) in enumerate(frames)]
    return {"frames": len(frames), "columns": sheet.columns, "rows": sheet.rows,
            "frame_width": sheet.frame_width, "frame_height": sheet.frame_height,
            "cells": cells}  # fmt: skip
