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
from .scene import Fireball, HomogeneousBox, Scene, SceneError, UserVolume

__all__ = [
    "JOB_VERSION",
    "USER_VOLUME_INCLUDE",
    "VOLUME_KIND_DEFINES",
    "build_job",
    "repo_root",
    "shader_defines",
    "write_job",
]

JOB_VERSION = 1

# The value of VKVOL_VOLUME_KIND that selects the volume function in march.comp.glsl.
VOLUME_KIND_DEFINES: dict[str, str] = {"homogeneous-box": "1", "fireball": "2", "user": "3"}

# The name the marcher includes a user volume function by (`shader.include_map`).
USER_VOLUME_INCLUDE = "vkvol_user_volume.glsl"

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
    elif isinstance(volume, UserVolume):
        mapped["params"] = list(volume.params)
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


def shader_defines(scene: Scene) -> dict[str, str]:
    """The preprocessor defines of the scene's module (docs/job-format.md, "Features"): a feature
    that is off has no define at all, so that a scene compiles only the features it uses."""
    render, lighting = scene.render, scene.lighting
    defines = {"VKVOL_VOLUME_KIND": VOLUME_KIND_DEFINES[scene.volume.kind]}
    if render.step_mode == "length":
        defines["VKVOL_STEP_BY_LENGTH"] = "1"
    if render.jitter:
        defines["VKVOL_FEATURE_JITTER"] = "1"
    if render.early_exit is not None:
        defines["VKVOL_FEATURE_EARLY_EXIT"] = "1"
    if lighting is not None:
        defines["VKVOL_FEATURE_LIGHTING"] = "1"
        if lighting.shadow_steps > 0:
            defines["VKVOL_FEATURE_SHADOWS"] = "1"
    if render.compositing == "classic":
        defines["VKVOL_COMPOSITING_CLASSIC"] = "1"
        if render.opacity_correction:
            defines["VKVOL_FEATURE_OPACITY_CORRECTION"] = "1"
        if render.fp16:
            defines["VKVOL_CLASSIC_FP16"] = "1"
    return defines


def _shader(scene: Scene, root: Path) -> dict[str, Any]:
    shaders = root / "shaders"
    shader: dict[str, Any] = {
        "source": str(shaders / "techniques" / "march.comp.glsl"),
        "include_dirs": [str(shaders / "include"), str(shaders)],
        "defines": shader_defines(scene),
    }
    if isinstance(scene.volume, UserVolume):
        shader["include_map"] = {USER_VOLUME_INCLUDE: str(scene.volume.source)}
    return shader


def _render(scene: Scene) -> dict[str, Any]:
    render = scene.render
    mapped: dict[str, Any] = {
        "steps": render.steps,
        "mode": render.mode,
        "background": list(render.background),
        # Read only by the modules whose defines use them, harmless to the others.
        "step_length": render.step_length,
        "seed": render.seed,
        "reference_step": render.reference_step,
    }
    if render.early_exit is not None:
        mapped["early_exit"] = render.early_exit
    return mapped


def _lighting(scene: Scene) -> dict[str, Any] | None:
    lighting = scene.lighting
    if lighting is None:
        return None
    return {
        "direction": list(lighting.direction),
        "color": list(lighting.color),
        "ambient": lighting.ambient,
        "albedo": lighting.albedo,
        "shadow_steps": lighting.shadow_steps,
    }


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
    image: dict[str, Any] = {
        "name": name,
        "shader": _shader(scene, root),
        "width": scene.image.width,
        "height": scene.image.height,
        "camera": {
            "eye": list(scene.camera.eye),
            "target": list(scene.camera.target),
            "up": list(scene.camera.up),
            "fov_y_deg": scene.camera.fov_y_deg,
        },
        "volume": _volume(scene),
        "render": _render(scene),
    }
    lighting = _lighting(scene)
    if lighting is not None:
        image["lighting"] = lighting
    image["params"] = scene.model_dump(mode="json", exclude_none=True)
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
