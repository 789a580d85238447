"""Baking a scene: the assets its volume needs, into a folder, listed in `bake.json`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..scene import Explosion, Fireball, Flame, Scene, TextureVolume
from .noise import NOISE_CELLS, NOISE_SIZE, bake_noise, check_noise_parameters
from .profile import bake_profile
from .store import BakeError, Baker, BakeResult, Report, write_manifest
from .volume import bake_ramp, bake_texture

__all__ = ["FlameAssets", "bake_scene", "flame_assets"]


def bake_scene(
    scene: Scene,
    out_dir: Path,
    *,
    scene_path: Path | None = None,
    overrides: Sequence[str] = (),
    noise: bool = False,
    noise_cells: int = NOISE_CELLS,
    noise_size: int = NOISE_SIZE,
    runner: Path | None = None,
    root: Path | None = None,
    report: Report | None = None,
) -> BakeResult:
    """Bake the scene's assets into `out_dir` and list them in `out_dir/bake.json` beside the
    other scenes baked there (written only when its content changes, so that a second bake of
    the same scene touches no file).

    Raises BakeError, VolumeFileError (the runner cannot read the volume file),
    RunnerNotFoundError and OSError.
    """
    if noise:
        check_noise_parameters(noise_size, noise_cells)
    out_dir.mkdir(parents=True, exist_ok=True)
    baker = Baker(out_dir, report)
    volume = scene.volume
    if isinstance(volume, Fireball | Explosion):
        bake_ramp(baker, "volume.gradient", volume.gradient)
    elif isinstance(volume, Flame):
        if volume.profile is None:
            bake_profile(baker, volume)
        bake_noise(baker, NOISE_SIZE, volume.noise_cells, root)
    elif isinstance(volume, TextureVolume):
        if volume.ramp is not None:
            bake_ramp(baker, "volume.ramp", volume.ramp)
        bake_texture(baker, volume, runner)
    if noise:
        bake_noise(baker, noise_size, noise_cells, root)
    manifest_path, manifest, written, key = write_manifest(
        baker,
        {
            "scene": str(scene_path.resolve()) if scene_path is not None else None,
            "overrides": list(overrides),
            "volume_kind": volume.kind,
        },
    )
    return BakeResult(out_dir, manifest_path, manifest, baker.assets, written, key)


@dataclass
class FlameAssets:
    profile: Path  # the profile image: the scene's own or the baked teardrop
    noise: Path  # the tileable noise texture, NOISE_SIZE^3 f32
    result: BakeResult


def flame_assets(scene: Scene, assets_dir: Path, *, root: Path | None = None) -> FlameAssets:
    """Bake a flame scene's profile (unless it names its own) and noise texture into
    `assets_dir`, as `vkvol bake` would: an asset already there is reused, not recomputed."""
    volume = scene.volume
    if not isinstance(volume, Flame):
        raise BakeError(f"only a flame has flame assets, not a {volume.kind} volume")
    result = bake_scene(scene, assets_dir, root=root)
    files = {asset.kind: assets_dir.absolute() / asset.file for asset in result.assets}
    profile = volume.profile if volume.profile is not None else files["profile"]
    return FlameAssets(profile=profile, noise=files["noise"], result=result)
