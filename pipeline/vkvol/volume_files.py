"""Volume files (`.vdb`, `.tif`/`.tiff`, `.raw`) read through `vkvol-runner volume-info`.

The pipeline never parses OpenVDB or TIFF volumes itself: the runner, which loads them for
rendering, also reports their dimensions and world bounds and converts them to raw f32 for baking
(docs/job-format.md, "Volume files"), so both sides see the same voxels.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .runner import find_runner

__all__ = [
    "RAW_SUFFIXES",
    "VOLUME_SUFFIXES",
    "VolumeFileError",
    "volume_info",
    "world_bounds",
]

VOLUME_SUFFIXES: tuple[str, ...] = (".vdb", ".tif", ".tiff", ".raw")
RAW_SUFFIXES: tuple[str, ...] = (".raw",)

# Reading a large VDB is slow on a small machine, but never this slow.
VOLUME_INFO_TIMEOUT_S = 300
_RUNNER_PREFIX = "vkvol-runner: error: "


class VolumeFileError(Exception):
    """The runner could not read a volume file; the message is the runner's, one line each."""


def volume_info(
    path: Path,
    *,
    dims: Sequence[int] | None = None,
    voxel_type: str | None = None,
    f32_out: Path | None = None,
    runner: Path | None = None,
) -> dict[str, Any]:
    """`vkvol-runner volume-info PATH [--dims X Y Z --type T] [--f32 OUT]`, its JSON stdout.

    Raises VolumeFileError with the runner's message when it fails, RunnerNotFoundError when
    there is no runner.
    """
    runner = find_runner() if runner is None else runner
    command = [str(runner), "volume-info", str(path)]
    if dims is not None:
        command += ["--dims", *map(str, dims)]
    if voxel_type is not None:
        command += ["--type", voxel_type]
    if f32_out is not None:
        command += ["--f32", str(f32_out)]
    try:
        done = subprocess.run(
            command,
            stdin=subprocess.DEVNULL,
            capture_output=True,
            text=True,
            encoding="utf-8",
            errors="replace",
            timeout=VOLUME_INFO_TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        raise VolumeFileError(
            f"vkvol-runner volume-info took over {VOLUME_INFO_TIMEOUT_S} s"
        ) from None
    except OSError as error:
        raise VolumeFileError(f"cannot start the runner {runner}: {error}") from None
    if done.returncode != 0:
        lines = [line.removeprefix(_RUNNER_PREFIX) for line in done.stderr.splitlines() if line]
        reason = "; ".join(lines) or f"vkvol-runner volume-info exited {done.returncode}"
        raise VolumeFileError(reason)
    try:
        info = json.loads(done.stdout)
    except json.JSONDecodeError:
        raise VolumeFileError(
            f"vkvol-runner volume-info printed no JSON: {done.stdout.strip()[:200]!r}"
        ) from None
    if not isinstance(info, dict) or not _is_dims(info.get("dims")):
        raise VolumeFileError(f"vkvol-runner volume-info printed no dims: {done.stdout.strip()}")
    return info


def world_bounds(info: dict[str, Any]) -> list[list[float]] | None:
    """The `world_bounds` of a volume-info answer as [[min], [max]], or None when it has none."""
    bounds = info.get("world_bounds")
    if bounds is None:
        return None
    if (
        not isinstance(bounds, list)
        or len(bounds) != 2
        or not all(
            isinstance(corner, list)
            and len(corner) == 3
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in corner)
            for corner in bounds
        )
        or not all(lo < hi for lo, hi in zip(bounds[0], bounds[1], strict=True))
    ):
        raise VolumeFileError(f"vkvol-runner volume-info gave unusable world_bounds {bounds}")
    return [[float(x) for x in corner] for corner in bounds]


def _is_dims(value: Any) -> bool:
    return (
        isinstance(value, list)
        and len(value) == 3
        and all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in value)
    )
