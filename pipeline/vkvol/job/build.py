"""Scene -> `job.json` for the runner, exactly as docs/job-format.md (version 1) describes it."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from ..bake import NOISE_SIZE, bake_scene, flame_assets
from ..files import write_json
from ..interface import interface
from ..lut import bake_gradient
from ..paths import repo_root
from ..runner.volume_files import texture_bounds
from ..scene import (
    AnalyticVolume,
    Explosion,
    Fireball,
    Flame,
    HomogeneousBox,
    Scene,
    SceneError,
    TextureVolume,
    UserVolume,
)

__all__ = [
    "ASSETS_DIR",
    "JOB_VERSION",
    "NOISE_TEXTURE_NAME",
    "PROFILE_PICTURE",
    "TECHNIQUE_SOURCES",
    "TEXTURE_NAME",
    "TEXTURE_RAMP_LUT",
    "USER_VOLUME_INCLUDE",
    "build_job",
    "shader_defines",
    "write_job",
]

JOB_VERSION = 1

_INTERFACE = interface()

# The shader files of each technique, in shaders/techniques (docs/job-format.md, `technique`).
TECHNIQUE_SOURCES: dict[str, tuple[str, ...]] = {
    "compute": ("march.comp.glsl",),
    "fragment": ("box_proxy.vert.glsl", "box_proxy.frag.glsl"),
    "slices": ("slices.vert.glsl", "slices.frag.glsl"),
}

# A flame's `pictures` entry (its profile) and `textures` entry (its noise), and the folder of
# the render's output folder its baked assets go into.
PROFILE_PICTURE = "profile"
NOISE_TEXTURE_NAME = "noise"
ASSETS_DIR = "assets"

# The `textures` entry of a texture volume and the `luts` entry of its transfer function.
TEXTURE_NAME = "volume"
SKIP_GRID_NAME = "skip_grid"  # the baked max grid of a texture volume
GRADIENTS_NAME = "gradients"  # its baked gradients
TEXTURE_RAMP_LUT = "ramp"

# The name the marcher includes a user volume function by (`shader.include_map`).
USER_VOLUME_INCLUDE = "vkvol_user_volume.glsl"

_IMAGE_NAME = re.compile(r"[A-Za-z0-9._-]+")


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
    elif isinstance(volume, AnalyticVolume):
        mapped["params"] = [volume.width]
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
    elif isinstance(volume, Flame):
        mapped.update(
            profile=PROFILE_PICTURE,
            noise_texture=NOISE_TEXTURE_NAME,
            noise_freq=volume.noise_freq,
            noise_amp=volume.noise_amp,
            octaves=volume.octaves,
            time=volume.time,
            time_scale=list(volume.time_scale),
        )
    elif isinstance(volume, Explosion):
        mapped.update(
            lut="gradient",
            noise_freq=volume.noise_freq,
            noise_amp=volume.noise_amp,
            octaves=volume.octaves,
            time=volume.time,
            time_scale=list(volume.time_scale),
            params=[
                volume.start_radius,
                volume.final_radius,
                volume.expansion_time,
                volume.thickness,
                volume.cooling_time,
                volume.fade_time,
                volume.time,
                0.0,
            ],
        )
    else:  # pragma: no cover - the schema's union has exactly these kinds
        raise AssertionError(f"unhandled volume kind {volume.kind!r}")
    return mapped


def shader_defines(scene: Scene) -> dict[str, str]:
    """The preprocessor defines of the scene's module (docs/job-format.md, "Features"): a feature
    that is off has no define at all, so that a scene compiles only the features it uses."""
    render, lighting = scene.render, scene.lighting
    defines = {"VKVOL_VOLUME_KIND": str(_INTERFACE.volume_kinds[scene.volume.kind])}
    if isinstance(scene.volume, TextureVolume):
        if scene.volume.ramp is not None:
            defines["VKVOL_TEXTURE_RAMP"] = "1"
        if scene.volume.empty_space_skipping:
            defines["VKVOL_FEATURE_EMPTY_SPACE_SKIP"] = "1"
        if scene.volume.gradients:
            defines["VKVOL_FEATURE_GRADIENTS"] = "1"
    if isinstance(scene.volume, AnalyticVolume):
        defines["VKVOL_ANALYTIC_SHAPE"] = str(_INTERFACE.analytic_shapes[scene.volume.shape])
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
    geometry = scene.geometry
    if geometry is not None:
        if geometry.has_surfaces:
            defines["VKVOL_FEATURE_SURFACES"] = "1"
        if geometry.depth_image is not None:
            defines["VKVOL_FEATURE_DEPTH_IMAGE"] = "1"
        if geometry.background_image is not None:
            defines["VKVOL_FEATURE_BACKGROUND_IMAGE"] = "1"
    return defines


def _shader(scene: Scene, root: Path) -> dict[str, Any]:
    shaders = root / "shaders"
    files = [
        str(shaders / "techniques" / name) for name in TECHNIQUE_SOURCES[scene.render.technique]
    ]
    shader: dict[str, Any] = {
        "source": files[0] if len(files) == 1 else files,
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


def _geometry(scene: Scene) -> dict[str, Any]:
    """The image keys of the scene's `[geometry]`: `surfaces`, `depth_image`, `background_image`."""
    geometry = scene.geometry
    if geometry is None:
        return {}
    keys: dict[str, Any] = {}
    if geometry.has_surfaces:
        keys["surfaces"] = {
            "planes": [list(plane) for plane in geometry.planes],
            "boxes": [[list(corner) for corner in box] for box in geometry.boxes],
        }
    if geometry.depth_image is not None:
        keys["depth_image"] = str(geometry.depth_image)
    if geometry.background_image is not None:
        keys["background_image"] = str(geometry.background_image)
    return keys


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
    assets_dir: Path | None = None,
) -> dict[str, Any]:
    """The job for one scene rendered as one image called `name` (the scene file's stem).

    A texture volume from an OpenVDB file without `bounds` asks `runner` (default: the one
    `find_runner` finds) for the file's world bounds; errors name `origin` when given. A flame's
    profile and noise texture are baked into `assets_dir` (`vkvol render` uses
    `DIR/assets`), reusing what is there; a flame without one is a ValueError. Raises
    SceneError, RunnerNotFoundError, BakeError and OSError (the assets cannot be written).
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
        "technique": scene.render.technique,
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
    image.update(_geometry(scene))
    image["params"] = scene.model_dump(mode="json", exclude_none=True, exclude={"sweep"})
    job: dict[str, Any] = {"version": JOB_VERSION}
    if isinstance(volume, Fireball | Explosion):
        job["luts"] = {"gradient": bake_gradient(volume.gradient).tolist()}
    elif isinstance(volume, Flame):
        if assets_dir is None:
            raise ValueError("a flame's job needs assets_dir, the folder its assets are baked into")
        assets = flame_assets(scene, assets_dir, root=root)
        job["pictures"] = {PROFILE_PICTURE: str(assets.profile)}
        job["textures"] = {
            NOISE_TEXTURE_NAME: {
                "path": str(assets.noise),
                "dims": [NOISE_SIZE] * 3,
                "type": "f32",
            }
        }
    elif isinstance(volume, TextureVolume):
        if volume.ramp is not None:
            job["luts"] = {TEXTURE_RAMP_LUT: bake_gradient(volume.ramp).tolist()}
        job["textures"] = {TEXTURE_NAME: _texture(volume)}
        if volume.empty_space_skipping or volume.gradients:
            if assets_dir is None:
                raise ValueError("a texture's baked grid and gradients need assets_dir")
            baked = bake_scene(scene, assets_dir, root=root)
            files = {a.kind: (assets_dir.absolute() / a.file, a.entry) for a in baked.assets}
            if volume.empty_space_skipping:
                path, entry = files["maxgrid"]
                job["textures"][SKIP_GRID_NAME] = {
                    "path": str(path),
                    "dims": entry["dims"],
                    "type": "f32",
                }
                image["volume"]["skip_grid"] = SKIP_GRID_NAME
            if volume.gradients:
                path, entry = files["gradient"]
                job["textures"][GRADIENTS_NAME] = {
                    "path": str(path),
                    "dims": entry["dims"],
                    "type": "f32",
                    "channels": 3,
                }
                image["volume"]["gradients"] = GRADIENTS_NAME
    job["images"] = [image]
    return job


def write_job(job: dict[str, Any], out_dir: Path) -> Path:
    """Write `out_dir/job.json` atomically."""
    return write_json(out_dir / "job.json", job)
