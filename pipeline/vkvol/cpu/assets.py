"""What the fp64 volume functions read of a scene: the flame's baked profile and noise (made as a
render makes them) and a texture volume's voxels, ramp and bounds (read as the runner uploads
them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..bake import NOISE_SIZE, flame_assets, gradients
from ..files import read_rgba
from ..lut import bake_gradient
from ..runner import RunnerNotFoundError
from ..runner.volume_files import VolumeFileError, read_voxels, texture_bounds
from ..scene import Scene, SceneError, TextureVolume
from .errors import NoClosedFormError
from .volumes import VolumeAssets


def _flame(scene: Scene, assets_dir: Path | None) -> VolumeAssets:
    if assets_dir is None:
        raise NoClosedFormError("the flame's fp64 integration needs its baked assets folder")
    files = flame_assets(scene, assets_dir)
    noise = np.fromfile(files.noise, dtype=np.float32).astype(np.float64)
    profile = read_rgba(files.profile).astype(np.float64)
    return VolumeAssets(noise=noise.reshape((NOISE_SIZE,) * 3), profile=profile)


def _texture(scene: Scene, runner: Path | None) -> VolumeAssets:
    volume = scene.volume
    assert isinstance(volume, TextureVolume)
    try:
        bounds = texture_bounds(volume, runner=runner)
        voxels = read_voxels(volume, runner)
    except (SceneError, VolumeFileError, RunnerNotFoundError) as error:
        raise NoClosedFormError(
            f"volume.file {volume.file}: the fp64 integrator reads its voxels as the runner "
            f"does: {error}"
        ) from None
    ramp = bake_gradient(volume.ramp) if volume.ramp is not None else None
    corners = np.array(bounds, dtype=np.float64)
    baked = None
    if volume.gradients and scene.lighting is not None:  # as the bake makes them for the runner
        size = (corners[1] - corners[0]) / np.array(voxels.shape[::-1])
        baked = gradients(voxels, size.tolist()).astype(np.float64)
    return VolumeAssets(voxels=voxels, ramp=ramp, bounds=corners, gradients=baked)


def volume_assets(
    scene: Scene, assets_dir: Path | None = None, runner: Path | None = None
) -> VolumeAssets:
    """The arrays `cpu.volumes.volume_samples` reads for the scene's volume (none for the
    purely procedural kinds)."""
    if scene.volume.kind == "flame":
        return _flame(scene, assets_dir)
    if scene.volume.kind == "texture":
        return _texture(scene, runner)
    return VolumeAssets()
