"""A completed job's own artifacts, made once from its tasks' results:

- the report (`report.json`): the job's scene, overrides and sweep, and per point its
  overrides, its GPU time, its count of NaN/Inf pixels and its images by content;
- the flipbook (`flipbook.png`): every point's PNG in one sheet, in point order, row by row,
  `columns` = ceil(sqrt(N)) wide, each frame in a cell the size of the largest (the layout a
  game's flipbook shader reads; the report gives columns, rows and the cell size), the frames
  scaled down (Lanczos) when the sheet would be over MAX_SHEET pixels on a side.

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

import numpy as np
from PIL import Image
from sqlalchemy import Engine, select, update
from sqlalchemy.orm import Session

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
        frames = [store.path(image["png"], ".png")
                  for _, _, result in tasks for image in result.get("images", [])]  # fmt: skip
        layout = _flipbook(frames, work / "flipbook.png") if "flipbook" in outputs else None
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
        if layout is not None:
            made["flipbook"] = f"{store.put(work / 'flipbook.png')}.png"
    with Session(engine) as session, session.begin():
        session.execute(
            update(JobRow)
            .where(JobRow.id == job_id, JobRow.artifacts.is_(None))
            .values(artifacts=made)
        )
    return made


def _flipbook(frames: list[Path], out: Path) -> dict[str, Any] | None:
    """Write the frames as one sheet; its layout, or None without frames."""
    if not frames:
        return None
    sizes = []
    for frame in frames:
        with Image.open(frame) as image:
            sizes.append(image.size)
    width, height = max(w for w, _ in sizes), max(h for _, h in sizes)
    columns = math.ceil(math.sqrt(len(frames)))
    rows = math.ceil(len(frames) / columns)
    scale = min(1.0, MAX_SHEET / (columns * width), MAX_SHEET / (rows * height))
    width, height = max(1, int(width * scale)), max(1, int(height * scale))
    images = []
    for frame, (w, h) in zip(frames, sizes, strict=True):
        with Image.open(frame) as image:
            image = image.convert("RGBA")
            if scale < 1.0:
                size = (max(1, int(w * scale)), max(1, int(h * scale)))
                image = image.resize(size, Image.Resampling.LANCZOS)
            images.append(np.asarray(image))
    sheet = np.zeros((rows * height, columns * width, 4), dtype=np.uint8)
    for n, image in enumerate(images):
        row, column = divmod(n, columns)
        top, left = row * height, column * width
        sheet[top : top + image.shape[0], left : left + image.shape[1]] = image
    Image.fromarray(sheet, "RGBA").save(out)
    return {"frames": len(images), "columns": columns, "rows": rows,
            "frame_width": width, "frame_height": height}  # fmt: skip
