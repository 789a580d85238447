"""The sweep's `manifest.json`: its settings, its points' records, the pipelines they used."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..job.manifest import PipelineEntry
from .config import SweepConfig
from .plan import Planned
from .records import PointRecord

__all__ = ["pipelines", "sweep_manifest"]


def pipelines(
    planned: Sequence[Planned], records: dict[str, PointRecord], built: list[PipelineEntry]
) -> list[dict[str, Any]]:
    """One entry per pipeline (shader permutation and technique) the sweep's rendered points
    used, with how many images it served, whether rendered by this run or an earlier one; those
    this run's runner built also carry its `compile_ms`, `cached` and `images_this_run`."""
    this_run = {(p.shader, p.technique): p for p in built}
    entries: dict[tuple[str, str], dict[str, Any]] = {}
    for item in planned:
        record = records.get(item.key)
        if record is None:
            continue
        which = (record.image.shader_hash, record.image.technique)
        entry = entries.setdefault(which, {"shader": which[0], "technique": which[1], "images": 0})
        entry["images"] += 1
    for which, entry in entries.items():
        built_here = this_run.get(which)
        entry["images_this_run"] = built_here.images if built_here is not None else 0
        if built_here is not None:
            entry.update(
                compile_ms=built_here.compile_ms,
                cached=built_here.cached,
                spirv_bytes=built_here.spirv_bytes,
                instructions=built_here.instructions,
            )
    return sorted(entries.values(), key=lambda e: (e["technique"], e["shader"]))


def _point(record: PointRecord) -> dict[str, Any]:
    """A point of the manifest: its record, with its name and files (relative to the sweep's
    folder) on top."""
    return {
        "name": record.name,
        "exr": record.exr,
        "png": record.png,
        **record.model_dump(mode="json"),
    }


def sweep_manifest(
    config: SweepConfig,
    planned: Sequence[Planned],
    records: dict[str, PointRecord],
    skipped: Sequence[str],
    failed: Sequence[str],
    *,
    complete: bool,
    built: list[PipelineEntry],
    rendered: int,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    done = [_point(records[p.key]) for p in planned if p.key in records]
    return {
        "version": 1,
        "scene": str(config.scene_path),
        "params": {p.key: list(p.values) for p in config.params},
        "zip": config.zip,
        "repeat": config.repeat,
        "warm_up": config.warm_up,
        "budget": {config.budget_metric: config.budget},
        "overrides": config.overrides,
        "complete": complete,
        "points_total": len(planned),
        "points_done": len(done),
        "rendered_this_run": rendered,
        "skipped": list(skipped),
        "failed": list(failed),
        "pipelines": pipelines(planned, records, built),
        "points": done,
        **(extra or {}),
    }
