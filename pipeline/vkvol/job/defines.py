"""The preprocessor defines of a scene's shader module: a feature that is off has no define at
all, so a scene compiles only the features it uses (docs/job-format.md, "Features")."""

from __future__ import annotations

from ..interface import interface
from ..scene import AnalyticVolume, Scene, TextureVolume
from ..scene.model import TURBULENT_KINDS

__all__ = ["shader_defines"]


def _volume_defines(scene: Scene) -> dict[str, str]:
    ids = interface()
    defines = {"VKVOL_VOLUME_KIND": str(ids.volume_kinds[scene.volume.kind])}
    volume = scene.volume
    if isinstance(volume, TextureVolume):
        if volume.ramp is not None:
            defines["VKVOL_TEXTURE_RAMP"] = "1"
        if volume.empty_space_skipping:
            defines["VKVOL_FEATURE_EMPTY_SPACE_SKIP"] = "1"
        if volume.gradients:
            defines["VKVOL_FEATURE_GRADIENTS"] = "1"
    if isinstance(volume, AnalyticVolume):
        defines["VKVOL_ANALYTIC_SHAPE"] = str(ids.analytic_shapes[volume.shape])
    return defines


def _render_defines(scene: Scene) -> dict[str, str]:
    render, lighting = scene.render, scene.lighting
    defines = {}
    if render.step_mode == "length":
        defines["VKVOL_STEP_BY_LENGTH"] = "1"
    if render.step_mode == "majorant":
        defines["VKVOL_STEP_BY_MAJORANT"] = "1"
    if render.jitter:
        defines["VKVOL_FEATURE_JITTER"] = "1"
    if render.early_exit is not None:
        defines["VKVOL_FEATURE_EARLY_EXIT"] = "1"
    if render.octave_limit is not None:
        defines["VKVOL_FEATURE_OCTAVE_LIMIT"] = "1"
    if render.noise_early_out and scene.volume.kind in TURBULENT_KINDS:
        defines["VKVOL_FEATURE_NOISE_EARLY_OUT"] = "1"
    if lighting is not None:
        defines["VKVOL_FEATURE_LIGHTING"] = "1"
        if lighting.shadow_steps > 0:
            defines["VKVOL_FEATURE_SHADOWS"] = "1"
        if lighting.light_volume is not None:
            defines["VKVOL_FEATURE_LIGHT_VOLUME"] = "1"
    if render.compositing == "classic":
        defines["VKVOL_COMPOSITING_CLASSIC"] = "1"
        if render.opacity_correction:
            defines["VKVOL_FEATURE_OPACITY_CORRECTION"] = "1"
        if render.fp16:
            defines["VKVOL_CLASSIC_FP16"] = "1"
    return defines


def _geometry_defines(scene: Scene) -> dict[str, str]:
    geometry = scene.geometry
    defines = {}
    if geometry is not None:
        if geometry.has_surfaces:
            defines["VKVOL_FEATURE_SURFACES"] = "1"
        if geometry.depth_image is not None:
            defines["VKVOL_FEATURE_DEPTH_IMAGE"] = "1"
        if geometry.background_image is not None:
            defines["VKVOL_FEATURE_BACKGROUND_IMAGE"] = "1"
    return defines


def shader_defines(scene: Scene) -> dict[str, str]:
    return {**_volume_defines(scene), **_render_defines(scene), **_geometry_defines(scene)}
