"""Point records: `points/NAME.json`, one per rendered point, written as each image arrives, so
that an interrupted sweep keeps what it rendered and a rerun finds it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from .config import POINTS_DIR
from .plan import Planned, series

__all__ = ["RECORD_VERSION", "load_records", "record_from_event", "remove_leftovers"]

RECORD_VERSION = 1


def load_records(points_dir: Path) -> dict[str, dict[str, Any]]:
    """Complete records by key: a record whose EXR and PNG are there."""
    records: dict[str, dict[str, Any]] = {}
    for path in sorted(points_dir.glob("*.json")) if points_dir.is_dir() else []:
        if path.name == "manifest.json" or path.name.startswith("."):
            continue
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(record, dict) or record.get("version") != RECORD_VERSION:
            continue
        out = points_dir.parent
        if all(
            isinstance(record.get(k), str) and (out / record[k]).is_file() for k in ("exr", "png")
        ):
            records[record["key"]] = record
    return records


def remove_leftovers(out: Path) -> None:
    """What a killed sweep into `out` left half-way: temporary files of the runner or of a
    record write, and the work folders of converged references (a finished one is removed by
    its own run)."""
    points_dir = out / POINTS_DIR
    if points_dir.is_dir():
        for path in points_dir.glob(".*"):
            if ".tmp" in path.name:
                path.unlink(missing_ok=True)
    for work in out.glob(".references-*"):
        if work.is_dir():
            shutil.rmtree(work, ignore_errors=True)


RECORD_FIELDS = (
    "series",
    "technique",
    "gpu_ms",
    "gpu_ms_runs",
    "cpu_ms",
    "samples",
    "samples_per_second",
    "exr",
    "png",
    "shader_hash",
)


def record_from_event(
    event: dict[str, Any], item: Planned, device: dict[str, str]
) -> dict[str, Any]:
    image = item.job["images"][0]
    return {
        "version": RECORD_VERSION,
        "key": item.key,
        "name": item.name,
        "index": item.point.index,
        "values": item.point.values,
        "technique": image.get("technique", "compute"),
        "series": series(image),
        "gpu_ms": float(event["gpu_ms"]),
        "gpu_ms_runs": [float(v) for v in event.get("gpu_ms_runs", [event["gpu_ms"]])],
        "cpu_ms": float(event.get("cpu_ms", 0.0)),
        "samples": int(event["samples"]),
        "samples_per_second": float(event.get("samples_per_second", 0.0)),
        "shader_hash": str(event.get("shader_hash", "")),
        "exr": f"{POINTS_DIR}/{event['exr']}",
        "png": f"{POINTS_DIR}/{event['png']}",
        "device": device.get("name", ""),
        "driver": device.get("driver", ""),
    }
