"""One job for a whole sweep: every point's image, with the ramps, textures and pictures they
name renamed by content, so that points sharing one upload it once."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..job.model import JOB_VERSION, Job
from .keys import canonical, sha256

__all__ = ["SHARED_TABLES", "merge_jobs"]

# The tables of a job whose entries images name, and the image keys that name them.
SHARED_TABLES: dict[str, tuple[str, ...]] = {
    "luts": ("lut",),
    "textures": ("texture", "noise_texture", "skip_grid", "gradients"),
    "pictures": ("profile",),
}


def _entry_json(entry: Any) -> Any:
    return entry.model_dump(mode="json") if hasattr(entry, "model_dump") else entry


def merge_jobs(jobs: Sequence[Job]) -> Job:
    """One job of every job's images. Their ramps, textures and pictures are renamed by content,
    so points that share one upload it once and points that differ cannot collide."""
    tables: dict[str, dict[str, Any]] = {table: {} for table in SHARED_TABLES}
    images = []
    for job in jobs:
        for original in job.images:
            image = original.model_copy(deep=True)
            for table, keys in SHARED_TABLES.items():
                entries = getattr(job, table)
                for key in keys:
                    name = getattr(image.volume, key)
                    if name is None:
                        continue
                    entry = entries[name]
                    renamed = f"{table[:-1]}-{sha256(canonical(_entry_json(entry)))[:16]}"
                    tables[table][renamed] = entry
                    setattr(image.volume, key, renamed)
            images.append(image)
    return Job(version=JOB_VERSION, images=images, **tables)
