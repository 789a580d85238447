"""One job for a whole sweep: every point's image, with the ramps, textures and pictures they
name renamed by content, so that points sharing one upload it once."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

from .keys import canonical, sha256

__all__ = ["SHARED_TABLES", "merge_jobs"]

# The tables of a job whose entries images name, and the image keys that name them.
SHARED_TABLES: dict[str, tuple[str, ...]] = {
    "luts": ("lut",),
    "textures": ("texture", "noise_texture", "skip_grid", "gradients"),
    "pictures": ("profile",),
}


def merge_jobs(jobs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One job of every job's images. Their ramps, textures and pictures are renamed by content,
    so points that share one upload it once and points that differ cannot collide."""
    merged: dict[str, Any] = {"version": jobs[0]["version"] if jobs else 1, "images": []}
    for job in jobs:
        for image in job["images"]:
            image = copy.deepcopy(image)
            for table, keys in SHARED_TABLES.items():
                entries = job.get(table, {})
                for key in keys:
                    name = image["volume"].get(key)
                    if name is None:
                        continue
                    entry = entries[name]
                    renamed = f"{table[:-1]}-{sha256(canonical(entry))[:16]}"
                    merged.setdefault(table, {})[renamed] = entry
                    image["volume"][key] = renamed
            merged["images"].append(image)
    return merged
