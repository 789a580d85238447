"""Exact images in fp64 of the media that have one: the homogeneous box, the analytic media
(a sphere, linear and quadratic ramps, a Gaussian, a step edge) and a texture volume without a
ramp, from the scene conventions alone (pixel centres, row 0 at the top, the pinhole camera),
cut by opaque geometry as the shaders cut them. The analytic integrals are along each ray's
chord in the box coordinates u(t) = start + t * rate of `vkvol_box_coordinates`; a texture's
piece by piece between the planes of its voxel centres."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from .assets import volume_assets
from .errors import NoClosedFormError
from .geometry import Surfaces, scene_geometry, scene_unreadable
from .integrator import View, box_chords, composite
from .volumes import VolumeAssets, bounds_of, texture

Array = npt.NDArray[np.float64]
_erf = np.frompyfunc(math.erf, 1, 1)

# The kinds with a closed form; a texture has one without a ramp (`closed_form_refusal`).
CLOSED_FORM_KINDS = ("homogeneous-box", "analytic", "texture")
# Rays of a texture integrated at once: each takes 2 points per piece, up to 2 (x + y + z + 1).
_TEXTURE_RAYS = 512

__all__ = [
    "CLOSED_FORM_KINDS",
    "NoClosedFormError",
    "closed_form_image",
    "closed_form_refusal",
    "optical_depth",
    "texture_depth",
]


def _medium_refusal(volume: Any) -> str | None:
    """Why the volume's medium has no closed form, or None when it has one."""
    if volume.kind not in CLOSED_FORM_KINDS:
        return (
            f"volume.kind = {volume.kind!r} has none: closed forms exist for homogeneous-box, "
            "analytic and a texture without a ramp"
        )
    if volume.kind == "texture" and volume.ramp is not None:
        return (
            "volume.ramp: a transfer function makes a texture's extinction no polynomial along "
            "a ray, so it has no closed form"
        )
    return None


def closed_form_refusal(scene: Any) -> str | None:
    """Why the scene has no closed-form image, or None when it has one."""
    if (why := _medium_refusal(scene.volume)) is not None:
        return why
    if scene.lighting is not None:
        return "the closed form has no [lighting]: it is the unlit medium alone; remove the table"
    return scene_unreadable(scene)


def texture_depth(
    volume: Any, assets: VolumeAssets, eye: Array, d: Array, t0: Array, t1: Array
) -> Array:
    """The optical depth over [t0, t1] of each ray (d: (N, 3)) through a texture without a ramp,
    exactly: the extinction is the density times the trilinear filter of the voxels, clamped to
    the edge voxels (volumes/texture.glsl), which between consecutive planes of voxel centres on
    every axis is a product of three linear functions of t, a polynomial of degree at most 3;
    2-point Gauss-Legendre integrates each such piece exactly. No step size, so a ray that only
    grazes a thin sheet of density gets it too."""
    assert assets.voxels is not None
    lo, hi = bounds_of(volume, assets)
    dims = assets.voxels.shape[::-1]  # x, y, z
    planes = [lo[a] + (np.arange(dims[a]) + 0.5) / dims[a] * (hi[a] - lo[a]) for a in range(3)]
    node = 1.0 / math.sqrt(3.0)
    depth = np.zeros(len(t0))
    rays = np.flatnonzero(t1 > t0)
    for first in range(0, len(rays), _TEXTURE_RAYS):
        block = rays[first : first + _TEXTURE_RAYS]
        a, b = t0[block, None], t1[block, None]
        cuts = [a, b]
        for axis in range(3):
            rate = d[block, axis : axis + 1]
            with np.errstate(divide="ignore", invalid="ignore"):
                crossing = (planes[axis][None, :] - eye[axis]) / rate
            cuts.append(np.where(rate == 0.0, a, crossing))  # parallel: no crossing
        ends = np.sort(np.clip(np.concatenate(cuts, axis=1), a, b), axis=1)
        middle, half = (ends[:, 1:] + ends[:, :-1]) / 2, (ends[:, 1:] - ends[:, :-1]) / 2
        for side in (-node, node):
            t = middle + side * half
            points = eye + t[..., None] * d[block, None, :]
            sigma, _ = texture(volume, points.reshape(-1, 3), lo, hi, assets)
            depth[block] += np.sum(sigma.reshape(t.shape) * half, axis=1)
    return depth


def _shape_depth(
    shape: str, width: float, start: Array, rate: Array, t0: Array, t1: Array
) -> Array:
    """The integral of the analytic shape s(u) (volumes/analytic.glsl) over [t0, t1]."""
    ux0, vx = start[0], rate[..., 0]
    if shape == "linear-ramp":
        return 0.5 * ((1 + ux0) * (t1 - t0) + vx * (t1**2 - t0**2) / 2)
    if shape == "quadratic-ramp":
        return ux0**2 * (t1 - t0) + ux0 * vx * (t1**2 - t0**2) + vx**2 * (t1**3 - t0**3) / 3
    if shape == "step-edge":
        with np.errstate(divide="ignore", invalid="ignore"):
            crossing = -ux0 / vx
        a = np.where(vx > 0, np.maximum(t0, crossing), t0)
        b = np.where(vx < 0, np.minimum(t1, crossing), t1)
        inside = np.where(vx == 0, ux0 > 0, b > a)
        return np.where(inside, np.where(vx == 0, t1 - t0, b - a), 0.0)
    a = np.sum(rate * rate, axis=-1)
    b = 2 * np.sum(start * rate, axis=-1)
    c = float(start @ start)
    if shape == "sphere":
        disc = b * b - 4 * a * (c - 1)
        root = np.sqrt(np.maximum(disc, 0.0))
        enter = np.maximum((-b - root) / (2 * a), t0)
        leave = np.minimum((-b + root) / (2 * a), t1)
        return np.where(disc > 0, np.maximum(leave - enter, 0.0), 0.0)
    if shape == "gaussian":
        # exp(-(a t^2 + b t + c) / (2 w^2)): complete the square and integrate with erf.
        w2 = 2 * width**2
        m = -b / (2 * a)
        k = np.exp(-(c - b * b / (4 * a)) / w2)
        s = np.sqrt(a / w2)
        erf = _erf(s * (t1 - m)).astype(np.float64) - _erf(s * (t0 - m)).astype(np.float64)
        return k * math.sqrt(math.pi) / (2 * s) * erf
    raise NoClosedFormError(f"volume.shape = {shape!r}: no closed form")


def optical_depth(
    scene: Any, surfaces: Surfaces | None = None, assets: VolumeAssets | None = None
) -> Array:
    """tau per pixel in closed form, (H, W), each chord ending at the first of `surfaces`; a
    texture reads its voxels from `assets` (loaded from its file when not given)."""
    volume = scene.volume
    if (why := _medium_refusal(volume)) is not None:
        raise NoClosedFormError(why)
    if assets is None:
        assets = volume_assets(scene)  # nothing for the kinds without files
    lo, hi = bounds_of(volume, assets)
    eye, d, hit, t_near, t_far = box_chords(
        scene.camera, scene.image.width, scene.image.height, lo, hi, surfaces
    )
    t0 = np.where(hit, t_near, 0.0)
    t1 = np.where(hit, t_far, 0.0)
    if volume.kind == "homogeneous-box":
        return volume.density * (t1 - t0)
    if volume.kind == "texture":
        shape = t0.shape
        depth = texture_depth(volume, assets, eye, d.reshape(-1, 3), t0.ravel(), t1.ravel())
        return depth.reshape(shape)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    start = (eye - centre) / half
    rate = d / half
    return volume.density * _shape_depth(volume.shape, volume.width, start, rate, t0, t1)


def closed_form_image(scene: Any, runner: Any = None) -> npt.NDArray[np.float32]:
    """The exact RGBA image (H, W, 4) as the runner writes it (render.mode), with [geometry]'s
    surfaces ending the chords and its background image behind. The closed forms know no
    light: a scene with [lighting] is refused, as is a texture with a ramp. A texture's voxels
    are read as the fp64 integrator reads them (OpenVDB and TIFF files through `runner`)."""
    if (why := closed_form_refusal(scene)) is not None:
        raise NoClosedFormError(why)
    surfaces, backdrop = scene_geometry(scene)
    assets = volume_assets(scene, runner=runner)
    tau = optical_depth(scene, surfaces, assets).reshape(-1)
    state = np.zeros((len(tau), 4))
    if scene.render.mode != "absorption":  # constant emission colour: the integral is c (1 - T)
        colour = scene.volume.emission if scene.volume.kind == "texture" else scene.volume.color
        state[:, :3] = -np.expm1(-tau)[:, None] * np.array(colour)
    state[:, 3] = tau
    lo, hi = bounds_of(scene.volume, assets)
    view = View(
        camera=scene.camera, width=scene.image.width, height=scene.image.height, box_min=lo,
        box_max=hi, absorption=scene.render.mode == "absorption",
        background=tuple(scene.render.background), backdrop=backdrop,
    )  # fmt: skip
    image = composite(view, state).reshape(scene.image.height, scene.image.width, 4)
    return image.astype(np.float32)
