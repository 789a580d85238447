"""Volume files (`.vdb`, `.tif`/`.tiff`, `.raw`) read through `vkvol-runner volume-info`.

The pipeline never parses OpenVDB or TIFF volumes itself: the runner, which loads them for
rendering, also reports their dimensions and world bounds and converts them to raw f32 for baking
and for the fp64 references (docs/job-format.md, "Volume files"), so every side sees the same
voxels.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..files import write_json
from ..paths import default_cache_dir
from ..scene import SceneError, TextureVolume
from .locate import RunnerNotFoundError, find_runner

if TYPE_CHECKING:  # numpy loads with the first voxels read
    import numpy as np
    import numpy.typing as npt

__all__ = [
    "VolumeFileError",
    "described",
    "read_voxels",
    "texture_bounds",
    "volume_info",
    "world_bounds",
]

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


def described(path: Path, runner: Path | None = None) -> dict[str, Any]:
    """`volume_info(path)`, kept in the cache folder (`volume-info/`) for as long as neither
    the file nor the runner changes (path, size, modification time and inode of both), so that
    rendering the same file again starts no second runner process to learn its bounds."""
    runner = find_runner() if runner is None else runner
    cache = default_cache_dir()
    try:
        identity = []
        for file in (path, runner):
            state = file.stat()
            identity.append([str(file.resolve()), state.st_size, state.st_mtime_ns, state.st_ino])
    except OSError:
        return volume_info(path, runner=runner)  # the runner names what is wrong
    key = hashlib.sha256(json.dumps(identity).encode()).hexdigest()[:32]
    kept = cache / "volume-info" / f"{key}.json" if cache is not None else None
    if kept is not None:
        try:
            info = json.loads(kept.read_text(encoding="utf-8"))
            if isinstance(info, dict) and _is_dims(info.get("dims")):
                return info
        except (OSError, ValueError):
            pass  # not kept yet, or damaged: ask the runner
    info = volume_info(path, runner=runner)
    if kept is not None:
        try:
            kept.parent.mkdir(parents=True, exist_ok=True)
            write_json(kept, info)
        except OSError:
            pass  # a cache that cannot be written costs a process next time, nothing more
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


def texture_bounds(
    volume: TextureVolume, origin: str | None = None, runner: Path | None = None
) -> list[list[float]]:
    """A texture volume's bounds: its own, else (an OpenVDB file) the file's world bounds, which
    `vkvol-runner volume-info` reads (once per file and runner: `described`). A file the runner
    cannot read is a SceneError naming volume.file (and `origin`, the scene file, when given)."""
    if volume.bounds is not None:
        return [list(corner) for corner in volume.bounds]
    prefix = f"{origin}: " if origin else ""
    where = f"volume.file = {json.dumps(str(volume.file))}"
    try:
        bounds = world_bounds(described(volume.file, runner=runner))
    except VolumeFileError as error:
        raise SceneError([f"{prefix}{where}: cannot read its world bounds: {error}"]) from None
    except RunnerNotFoundError as error:
        raise RunnerNotFoundError(
            f"{prefix}{where}: its world bounds (volume.bounds is not set) need the runner: {error}"
        ) from None
    if bounds is None:  # pragma: no cover - the schema asks .raw and TIFF files for bounds
        raise SceneError([f"{prefix}{where}: has no world bounds; set volume.bounds"])
    return bounds


_RAW_TYPES = {"u8": ("<u1", 255.0), "u16": ("<u2", 65535.0), "f32": ("<f4", None)}


def read_voxels(volume: TextureVolume, runner: Path | None = None) -> npt.NDArray[np.float64]:
    """A texture volume's voxels, (D, H, W) in fp64, as the runner uploads them: a .raw file
    read here (x fastest, little-endian, u8 and u16 scaled to [0, 1]); a TIFF or OpenVDB file
    converted to raw f32 by `vkvol-runner volume-info --f32`. Raises VolumeFileError saying why
    a file cannot be read."""
    import numpy as np

    if volume.file.suffix.lower() == ".raw":
        assert volume.dims is not None and volume.type is not None  # the schema asks for them
        dtype, scale = _RAW_TYPES[volume.type]
        width, height, depth = volume.dims
        expected = width * height * depth * np.dtype(dtype).itemsize
        size = volume.file.stat().st_size
        if size != expected:
            raise VolumeFileError(
                f"is {size} bytes, {width}x{height}x{depth} {volume.type} voxels need {expected}"
            )
        values = np.fromfile(volume.file, dtype=dtype).astype(np.float64)
        return (values / scale if scale else values).reshape(depth, height, width)
    with tempfile.TemporaryDirectory(prefix="vkvol-voxels-") as temporary:
        converted = Path(temporary) / "voxels.f32"
        info = volume_info(volume.file, f32_out=converted, runner=runner)
        width, height, depth = (int(n) for n in info["dims"])
        values = np.fromfile(converted, dtype="<f4").astype(np.float64)
    if values.size != width * height * depth:
        raise VolumeFileError(
            f"the runner converted {values.size} voxels, expected {width}x{height}x{depth}"
        )
    return values.reshape(depth, height, width)
