"""The sweep's `manifest.json`: its settings, its points' records, the pipelines they used."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .config import SweepConfig
from .plan import Planned

__all__ = ["pipelines", "sweep_manifest"]


def pipelines(
    planned: Sequence[Planned], records: dict[str, dict[str, Any]], built: list[dict[str, Any]]
) -> list[dict[str, Any]]:
    """One entry per pipeline (shader permutation and technique) the sweep's rendered points
    used, with how many images it served, whether rendered by this run or an earlier one; those
    this run's runner built also carry its `compile_ms`, `cached` and `images_this_run`."""
    this_run = {(p.get("shader"), p.get("technique")): p for p in built}
    entries: dict[tuple[str, str], dict[str, Any]] = {}
    for item in planned:
        record = records.get(item.key)
        if record is None:
            continue
        which = (record.get("shader_hash", ""), record.get("technique", ""))
        entry = entries.setdefault(which, {"shader": which[0], "technique": which[1], "images": 0})
        entry["images"] += 1
    for which, entry in entries.items():
        runner_entry = this_run.get(which, {})
        entry["images_this_run"] = runner_entry.get("images", 0)
        entry.update({k: runner_entry[k] for k in ("compile_ms", "cached") if k in runner_entry})
    return sorted(entries.values(), key=lambda e: (e["technique"], e["shader"]))


def sweep_manifest(
    config: SweepConfig,
    planned: Sequence[Planned],
    records: dict[str, dict[str, Any]],
    skipped: Sequence[str],
    *,
    complete: bool,
    built: list[dict[str, Any]],
    rendered: int,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    done = [records[p.key] for p in planned if p.key in records]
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
        "pipelines": pipelines(planned, records, built),
        "points": done,
        **(extra or {}),
    }
