"""The reference image of a scene in fp64: its closed form where it has one (the homogeneous
box and the analytic media), else the converged integration of its ported volume function (the
procedural volumes and texture volumes, lit or not)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..files import write_rgba
from ..scene import Scene
from .assets import volume_assets
from .closed_form import (
    CLOSED_FORM_KINDS,
    NoClosedFormError,
    closed_form_image,
    closed_form_refusal,
)
from .converge import converge_rays
from .geometry import scene_geometry, scene_unreadable
from .integrator import Converged, Lighting, View, march
from .volumes import VolumeAssets, bounds_of, diffuse, volume_samples

__all__ = [
    "CLOSED_FORM_KINDS",
    "INTEGRATED_KINDS",
    "PROCEDURAL_KINDS",
    "integrated_reference",
    "march_scene",
    "not_integrable",
    "scene_view",
    "write_reference",
]

# The procedural volumes, whose shader functions are ported to fp64, and every kind the fp64
# integrator renders: those, the texture volumes (read from their files) and the media that have
# a closed form unlit (integrated when they are lit). Only a user's GLSL function is not ported.
PROCEDURAL_KINDS = ("fireball", "explosion", "flame")
INTEGRATED_KINDS = (*PROCEDURAL_KINDS, *CLOSED_FORM_KINDS)  # the latter include "texture"


def not_integrable(scene: Scene) -> str | None:
    """Why the fp64 integrator cannot make the scene's image, or None when it can."""
    kind = scene.volume.kind
    if kind not in INTEGRATED_KINDS:
        return f"volume.kind = {kind!r}: the fp64 integrator ports " + ", ".join(INTEGRATED_KINDS)
    return scene_unreadable(scene)


def integrated_reference(
    scene: Scene,
    tolerance: float = 1e-3,
    start: int = 64,
    max_steps: int = 4096,
    assets_dir: Path | None = None,
    runner: Path | None = None,
    *,
    checkpoint: Path | None = None,
    fingerprint: str = "",
    workers: int | None = None,
) -> Converged:
    """A procedural or texture volume's image in fp64, each ray converged to `tolerance` by
    step doubling on every core (`converge.converge_rays`; with `checkpoint` and `fingerprint`
    an interrupted reference resumes at its last doubling). The flame reads its baked profile
    and noise, made in `assets_dir` as a render makes them; a texture volume reads its voxels
    (TIFF and OpenVDB files through `runner`).

    Emission, absorption and, with [lighting], single scattering of the directional light, its
    shadow rays marched and refined with the eye rays (`integrator.Lighting`); [geometry]'s
    surfaces end the eye rays and its background image is composited (`geometry`); baked
    gradients add Lambert's term. An image the integrator cannot read is a NoClosedFormError.
    Empty-space skipping does not change the image, so it does not matter here."""
    refused = not_integrable(scene)
    if refused is not None:
        raise NoClosedFormError(refused)
    assets = volume_assets(scene, assets_dir, runner)
    return converge_rays(
        scene_view(scene, assets),
        lambda p: volume_samples(scene.volume, p, assets),
        tolerance,
        start,
        max_steps,
        workers=workers,
        checkpoint=checkpoint,
        fingerprint=fingerprint,
    )


def march_scene(scene: Scene, steps: int, assets: VolumeAssets) -> npt.NDArray[np.float64]:
    """The scene's image marched in fp64 at `steps` samples per ray (its volume's assets read)."""
    return march(
        scene_view(scene, assets), lambda p: volume_samples(scene.volume, p, assets), steps
    )


def scene_view(scene: Scene, assets: VolumeAssets) -> View:
    """What the fp64 march needs of the scene besides its volume function."""
    box_min, box_max = bounds_of(scene.volume, assets)
    lighting = None
    if scene.lighting is not None:
        light = scene.lighting
        direction = np.array(light.direction, dtype=np.float64)
        direction /= np.linalg.norm(direction)
        lighting = Lighting(
            direction=direction,
            color=np.array(light.color, dtype=np.float64),
            ambient=light.ambient,
            albedo=light.albedo,
            shadows=light.shadowed,
            box_min=box_min,
            box_max=box_max,
            diffuse=None
            if assets.gradients is None
            else lambda p: diffuse(p, direction, box_min, box_max, assets),
        )
    surfaces, backdrop = scene_geometry(scene)
    return View(
        camera=scene.camera,
        width=scene.image.width,
        height=scene.image.height,
        box_min=box_min,
        box_max=box_max,
        absorption=scene.render.mode == "absorption",
        background=tuple(scene.render.background),
        lighting=lighting,
        surfaces=surfaces,
        backdrop=backdrop,
    )


def write_reference(scene: Scene, path: Path, tolerance: float = 1e-3) -> str:
    """Write the reference EXR: closed form where there is one, else the converged fp64
    integration. Returns how it was made."""
    if closed_form_refusal(scene) is not None:
        # Kept after each doubling beside the reference, so that an interrupted one resumes.
        converged = integrated_reference(
            scene,
            tolerance,
            assets_dir=path.parent / "assets",
            checkpoint=path.with_name(f".{path.stem}.partial.npz"),
            fingerprint=hashlib.sha256(scene.model_dump_json().encode("utf-8")).hexdigest(),
        )
        image = converged.image.astype(np.float32)
        how = (
            f"fp64 integration, {converged.steps} steps, last doubling changed "
            f"{converged.change:.2e} (tolerance {tolerance:g})"
        )
    else:
        image = closed_form_image(scene)
        how = "closed form"
    write_rgba(path, image)
    return how
