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
from .paths import repo_root
from .runner import RunnerNotFoundError
from .scene import Fireball, HomogeneousBox, Scene, SceneError, TextureVolume, UserVolume
from .volume_files import VolumeFileError, volume_info, world_bounds

__all__ = [
    "JOB_VERSION",
    "TEXTURE_NAME",
    "TEXTURE_RAMP_LUT",
    "USER_VOLUME_INCLUDE",
    "VOLUME_KIND_DEFINES",
    "build_job",
    "repo_root",
    "shader_defines",
    "texture_bounds",
    "write_job",
]

JOB_VERSION = 1

# The value of VKVOL_VOLUME_KIND that selects the volume function in march.comp.glsl.
VOLUME_KIND_DEFINES: dict[str, str] = {
    "homogeneous-box": "1",
    "fireball": "2",
    "user": "3",
    "texture": "4",
}

# The `textures` entry of a texture volume and the `luts` entry of its transfer function.
TEXTURE_NAME = "volume"
TEXTURE_RAMP_LUT = "ramp"

# The name the marcher includes a user volume function by (`shader.include_map`).
USER_VOLUME_INCLUDE = "vkvol_user_volume.glsl"

_IMAGE_NAME = re.compile(r"[A-Za-z0-9._-]+")


def texture_bounds(
    volume: TextureVolume, origin: str | None = None, runner: Path | None = None
) -> list[list[float]]:
    """A texture volume's bounds: its own, else (an OpenVDB file) the file's world bounds, which
    `vkvol-runner volume-info` reads. A file the runner cannot read is a SceneError naming
    volume.file (and `origin`, the scene file, when given)."""
    if volume.bounds is not None:
        return [list(corner) for corner in volume.bounds]
    prefix = f"{origin}: " if origin else ""
    where = f"volume.file = {json.dumps(str(volume.file))}"
    try:
        bounds = world_bounds(volume_info(volume.file, runner=runner))
    except VolumeFileError as error:
        raise SceneError([f"{prefix}{where}: cannot read its world bounds: {error}"]) from None
    except RunnerNotFoundError as error:
        raise RunnerNotFoundError(
            f"{prefix}{where}: its world bounds (volume.bounds is not set) need the runner: {error}"
        ) from None
    if bounds is None:  # pragma: no cover - the schema asks .raw and TIFF files for bounds
        raise SceneError([f"{prefix}{where}: has no world bounds; set volume.bounds"])
    return bounds


def _volume(scene: Scene, bounds: list[list[float]]) -> dict[str, Any]:
    volume = scene.volume
    mapped: dict[str, Any] = {
        "bounds_min": list(bounds[0]),
        "bounds_max": list(bounds[1]),
        "density": volume.density,
    }
    if isinstance(volume, TextureVolume):
        mapped["texture"] = TEXTURE_NAME
        if volume.ramp is not None:
            mapped["lut"] = TEXTURE_RAMP_LUT
        else:
            mapped["color"] = volume.emission
    elif isinstance(volume, HomogeneousBox):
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
    if isinstance(scene.volume, TextureVolume) and scene.volume.ramp is not None:
        defines["VKVOL_TEXTURE_RAMP"] = "1"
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


def _texture(volume: TextureVolume) -> dict[str, Any]:
    texture: dict[str, Any] = {"path": str(volume.file)}
    if volume.dims is not None:
        texture["dims"] = list(volume.dims)
    if volume.type is not None:
        texture["type"] = volume.type
    return texture


def build_job(
    scene: Scene,
    name: str,
    root: Path | None = None,
    *,
    origin: str | None = None,
    runner: Path | None = None,
) -> dict[str, Any]:
    """The job for one scene rendered as one image called `name` (the scene file's stem).

    A texture volume from an OpenVDB file without `bounds` asks `runner` (default: the one
    `find_runner` finds) for the file's world bounds; errors name `origin` when given.
    """
    if not _IMAGE_NAME.fullmatch(name):
        raise SceneError(
            [
                f"{name!r}: an image name (the scene file's stem) may use only letters, digits, "
                "'.', '_' and '-'"
            ]
        )
    root = repo_root() if root is None else root
    volume = scene.volume
    if isinstance(volume, TextureVolume):
        bounds = texture_bounds(volume, origin, runner)
    else:
        bounds = volume.bounds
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
        "volume": _volume(scene, bounds),
        "render": _render(scene),
    }
    lighting = _lighting(scene)
    if lighting is not None:
        image["lighting"] = lighting
    image["params"] = scene.model_dump(mode="json", exclude_none=True)
    job: dict[str, Any] = {"version": JOB_VERSION}
    if isinstance(volume, Fireball):
        job["luts"] = {"gradient": bake_gradient(volume.gradient).tolist()}
    elif isinstance(volume, TextureVolume):
        if volume.ramp is not None:
            job["luts"] = {TEXTURE_RAMP_LUT: bake_gradient(volume.ramp).tolist()}
        job["textures"] = {TEXTURE_NAME: _texture(volume)}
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
