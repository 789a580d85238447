"""Scene -> `job.json` for the runner, exactly as docs/job-format.md (version 1) describes it."""

from __future__ import annotations

import contextlib
import json
import os
import re
import tempfile
from pathlib import Path
from typing import Any

from .lut import bake_gradient
from .scene import Fireball, HomogeneousBox, Scene, SceneError

__all__ = [
    "JOB_VERSION",
    "VOLUME_KIND_DEFINES",
    "build_job",
    "repo_root",
    "write_job",
]

JOB_VERSION = 1

# The value of VKVOL_VOLUME_KIND that selects the volume function in march.comp.glsl.
VOLUME_KIND_DEFINES: dict[str, str] = {"homogeneous-box": "1", "fireball": "2"}

_IMAGE_NAME = re.compile(r"[A-Za-z0-9._-]+")


def repo_root() -> Path:
    """The vkvol checkout (shaders, build): `$VKVOL_ROOT`, else the folder above `pipeline/`."""
    override = os.environ.get("VKVOL_ROOT")
    if override:
        return Path(override).resolve()
    return Path(__file__).resolve().parents[2]


def _volume(scene: Scene) -> dict[str, Any]:
    volume = scene.volume
    mapped: dict[str, Any] = {
        "bounds_min": list(volume.bounds[0]),
        "bounds_max": list(volume.bounds[1]),
        "density": volume.density,
    }
    if isinstance(volume, HomogeneousBox):
        mapped["color"] = list(volume.color)
    elif isinstance(volume, Fireball):
        mapped.update(
            lut="gradient",
            noise_freq=volume.noise_freq,
            noise_amp=volume.noise_amp,
            distance_scale=volume.distance_scale,
            octaves=volume.octaves,
            time=volume.time,
            time_scale=list(volume.time_scale),
        )
    else:  # pragma: no cover - the schema's union has exactly these kinds
        raise AssertionError(f"unhandled volume kind {volume.kind!r}")
    return mapped


def build_job(scene: Scene, name: str, root: Path | None = None) -> dict[str, Any]:
    """The job for one scene rendered as one image called `name` (the scene file's stem)."""
    if not _IMAGE_NAME.fullmatch(name):
        raise SceneError(
            [
                f"{name!r}: an image name (the scene file's stem) may use only letters, digits, "
                "'.', '_' and '-'"
            ]
        )
    root = repo_root() if root is None else root
    shaders = root / "shaders"
    image: dict[str, Any] = {
        "name": name,
        "shader": {
            "source": str(shaders / "techniques" / "march.comp.glsl"),
            "include_dirs": [str(shaders / "include"), str(shaders)],
            "defines": {"VKVOL_VOLUME_KIND": VOLUME_KIND_DEFINES[scene.volume.kind]},
        },
        "width": scene.image.width,
        "height": scene.image.height,
        "camera": {
            "eye": list(scene.camera.eye),
            "target": list(scene.camera.target),
            "up": list(scene.camera.up),
            "fov_y_deg": scene.camera.fov_y_deg,
        },
        "volume": _volume(scene),
        "render": {
            "steps": scene.render.steps,
            "mode": scene.render.mode,
            "background": list(scene.render.background),
        },
        "params": scene.model_dump(mode="json"),
    }
    job: dict[str, Any] = {"version": JOB_VERSION}
    if isinstance(scene.volume, Fireball):
        job["luts"] = {"gradient": bake_gradient(scene.volume.gradient).tolist()}
    job["images"] = [image]
    return job


def write_job(job: dict[str, Any], out_dir: Path) -> Path:
    """Write `out_dir/job.json` atomically (temporary file in the same folder, then rename)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "job.json"
    text = json.dumps(job, indent=2, allow_nan=False) + "\n"
    fd, temporary = tempfile.mkstemp(dir=out_dir, prefix=".job-", suffix=".json.tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as file:
            file.write(text)
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise
    return path
