"""Scene -> job: the technique and its shaders, the defines of the features the scene uses, the
volume's continuous parameters under the scene's own names, its ramps, textures and pictures,
every file named relative to the job's folder (`vkvol.job.stage`)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from ..files import write_json
from ..lut import bake_gradient
from ..paths import repo_root
from ..runner.volume_files import texture_bounds
from ..scene import Explosion, Fireball, Flame, Scene, SceneError, TextureVolume, UserVolume
from . import model
from .defines import shader_defines
from .stage import Stager

__all__ = [
    "ASSETS_DIR",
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

# The shader files of each technique, in shaders/techniques (docs/job-format.md, `technique`).
TECHNIQUE_SOURCES: dict[str, tuple[str, ...]] = {
    "compute": ("march.comp.glsl",),
    "fragment": ("box_proxy.vert.glsl", "box_proxy.frag.glsl"),
    "slices": ("slices.vert.glsl", "slices.frag.glsl"),
}
# The light pass, added to any technique's stages when the scene has a light volume.
LIGHT_PASS_SOURCE = "light_volume.comp.glsl"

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
GRADIENT_LUT = "gradient"  # the fireball's and the explosion's ramp

# The name the marcher includes a user volume function by (`shader.include_map`).
USER_VOLUME_INCLUDE = "vkvol_user_volume.glsl"

_IMAGE_NAME = re.compile(r"[A-Za-z0-9._-]+")
# The scene's volume keys the job carries under the same names, where the kind has them.
_NOISE_KEYS = ("noise_freq", "noise_amp", "distance_scale", "octaves", "time", "time_scale")


def _volume(scene: Scene, bounds: list[list[float]]) -> model.Volume:
    volume = scene.volume
    fields: dict[str, Any] = {
        "bounds_min": list(bounds[0]),
        "bounds_max": list(bounds[1]),
        "density": volume.density,
    }
    fields.update({k: getattr(volume, k) for k in _NOISE_KEYS if hasattr(volume, k)})
    if isinstance(volume, TextureVolume):
        fields["texture"] = TEXTURE_NAME
        if volume.ramp is not None:
            fields["lut"] = TEXTURE_RAMP_LUT
        else:
            fields["color"] = volume.emission
    elif isinstance(volume, Fireball | Explosion):
        fields["lut"] = GRADIENT_LUT
    elif isinstance(volume, Flame):
        fields.update(profile=PROFILE_PICTURE, noise_texture=NOISE_TEXTURE_NAME)
    else:  # the homogeneous box, the analytic media, a user function
        fields["color"] = list(volume.color)
    if isinstance(volume, Explosion):
        explosion_keys = model.Explosion.model_fields
        fields["explosion"] = model.Explosion(**{k: getattr(volume, k) for k in explosion_keys})
    if isinstance(volume, UserVolume):
        fields["params"] = list(volume.params)
    if volume.kind == "analytic":
        fields["width"] = volume.width
    return model.Volume(**fields)


def _shader(scene: Scene, stager: Stager, root: Path) -> model.Shader:
    shaders = stager.shader_tree(root / "shaders")
    files = [
        stager.relative(shaders / "techniques" / name)
        for name in TECHNIQUE_SOURCES[scene.render.technique]
    ]
    defines = shader_defines(scene)
    if "VKVOL_FEATURE_LIGHT_VOLUME" in defines:
        files.append(stager.relative(shaders / "techniques" / LIGHT_PASS_SOURCE))
    include_map = {}
    if isinstance(scene.volume, UserVolume):
        user = stager.user_function(scene.volume.source)
        include_map[USER_VOLUME_INCLUDE] = stager.relative(user)
    return model.Shader(
        source=files[0] if len(files) == 1 else files,
        include_dirs=[stager.relative(shaders / "include"), stager.relative(shaders)],
        defines=defines,
        include_map=include_map,
    )


def _render(scene: Scene) -> model.Render:
    render = scene.render
    return model.Render(
        steps=render.steps,
        mode=render.mode,
        background=list(render.background),
        # Read only by the modules whose defines use them, harmless to the others.
        step_length=render.step_length,
        early_exit=1.0 if render.early_exit is None else render.early_exit,
        seed=render.seed,
        reference_step=render.reference_step,
        octave_limit=1.0 if render.octave_limit is None else render.octave_limit,
        optical_step=render.optical_step,
    )


def _lighting(scene: Scene) -> model.Lighting | None:
    lighting = scene.lighting
    if lighting is None:
        return None
    fields = lighting.model_dump()
    fields["light_volume"] = fields["light_volume"] or 0  # the job's 0 is none
    return model.Lighting(**fields)


def _geometry(scene: Scene, stager: Stager) -> dict[str, Any]:
    """The image keys of the scene's `[geometry]`: `surfaces`, `depth_image`, `background_image`."""
    geometry = scene.geometry
    if geometry is None:
        return {}
    keys: dict[str, Any] = {}
    if geometry.has_surfaces:
        keys["surfaces"] = model.Surfaces(planes=geometry.planes, boxes=geometry.boxes)
    for key in ("depth_image", "background_image"):
        path = getattr(geometry, key)
        if path is not None:
            keys[key] = stager.data_file(path)
    return keys


def _texture(volume: TextureVolume, stager: Stager) -> model.Texture:
    return model.Texture(path=stager.data_file(volume.file), dims=volume.dims, type=volume.type)


def _baked_texture(path: Path, entry: dict[str, Any], stager: Stager) -> model.Texture:
    return model.Texture(
        path=stager.data_file(path), dims=entry["dims"], type="f32", channels=entry["channels"]
    )


def _tables(
    scene: Scene, stager: Stager, assets_dir: Path | None, root: Path, runner: Path | None
) -> dict[str, Any]:
    """The job's `luts`, `textures` and `pictures` for the scene's volume, its assets baked
    into `assets_dir` (a texture's grids by `runner`)."""
    volume = scene.volume
    tables: dict[str, Any] = {"luts": {}, "textures": {}, "pictures": {}}
    if isinstance(volume, Fireball | Explosion):
        tables["luts"][GRADIENT_LUT] = bake_gradient(volume.gradient).tolist()
    elif isinstance(volume, Flame):
        if assets_dir is None:
            raise ValueError("a flame's job needs assets_dir, the folder its assets are baked into")
        from ..bake import NOISE_SIZE, flame_assets  # the bakers load with a scene that needs them

        assets = flame_assets(scene, assets_dir, root=root)
        tables["pictures"][PROFILE_PICTURE] = stager.data_file(assets.profile)
        tables["textures"][NOISE_TEXTURE_NAME] = model.Texture(
            path=stager.data_file(assets.noise), dims=[NOISE_SIZE] * 3, type="f32"
        )
    elif isinstance(volume, TextureVolume):
        if volume.ramp is not None:
            tables["luts"][TEXTURE_RAMP_LUT] = bake_gradient(volume.ramp).tolist()
        tables["textures"][TEXTURE_NAME] = _texture(volume, stager)
        if volume.empty_space_skipping or volume.gradients:
            if assets_dir is None:
                raise ValueError("a texture's baked grid and gradients need assets_dir")
            from ..bake import bake_scene

            baked = bake_scene(scene, assets_dir, root=root, runner=runner)
            files = {a.kind: (assets_dir.absolute() / a.file, a.entry) for a in baked.assets}
            if volume.empty_space_skipping:
                tables["textures"][SKIP_GRID_NAME] = _baked_texture(*files["maxgrid"], stager)
            if volume.gradients:
                tables["textures"][GRADIENTS_NAME] = _baked_texture(*files["gradient"], stager)
    return tables


def build_job(
    scene: Scene,
    name: str,
    stager: Stager,
    *,
    root: Path | None = None,
    origin: str | None = None,
    runner: Path | None = None,
    assets_dir: Path | None = None,
) -> model.Job:
    """The job for one scene rendered as one image called `name` (the scene file's stem), its
    files staged by `stager` for the folder the job is written into.

    A texture volume from an OpenVDB file without `bounds` asks `runner` (default: the one
    `find_runner` finds) for the file's world bounds; errors name `origin` when given. A flame's
    profile and noise texture (and a texture's max grid and gradients) are baked into
    `assets_dir` (`vkvol render` uses `DIR/assets`), reusing what is there. Raises SceneError,
    RunnerNotFoundError, BakeError, StageError and OSError (the assets cannot be written).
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
    bounds = (
        texture_bounds(volume, origin, runner)
        if isinstance(volume, TextureVolume)
        else volume.bounds
    )
    tables = _tables(scene, stager, assets_dir, root, runner)
    volume_fields = _volume(scene, bounds)
    if isinstance(volume, TextureVolume):
        volume_fields.skip_grid = SKIP_GRID_NAME if volume.empty_space_skipping else None
        volume_fields.gradients = GRADIENTS_NAME if volume.gradients else None
    image = model.Image(
        name=name,
        technique=scene.render.technique,
        shader=_shader(scene, stager, root),
        width=scene.image.width,
        height=scene.image.height,
        camera=model.Camera(**scene.camera.model_dump()),
        volume=volume_fields,
        render=_render(scene),
        lighting=_lighting(scene),
        metadata=scene.model_dump(mode="json", exclude_none=True, exclude={"sweep"}),
        **_geometry(scene, stager),
    )
    return model.Job(version=model.JOB_VERSION, images=[image], **tables)


def job_json(job: model.Job) -> dict[str, Any]:
    """The job as the JSON object written to job.json (optional tables left out when empty)."""
    return job.model_dump(mode="json", exclude_none=True)


def write_job(job: model.Job, out_dir: Path) -> Path:
    """Write `out_dir/job.json` atomically."""
    return write_json(out_dir / "job.json", job_json(job))
