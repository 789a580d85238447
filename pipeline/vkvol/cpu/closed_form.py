"""Exact images in fp64 of the media that have one: the homogeneous box and the analytic media
(a sphere, linear and quadratic ramps, a Gaussian, a step edge), from the scene conventions alone
(pixel centres, row 0 at the top, the pinhole camera), cut by opaque geometry as the shaders
cut them. The integrals are along each ray's chord
in the box coordinates u(t) = start + t * rate of `vkvol_box_coordinates`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from .geometry import Surfaces, scene_geometry, scene_unreadable
from .integrator import View, box_chords, composite

Array = npt.NDArray[np.float64]
_erf = np.frompyfunc(math.erf, 1, 1)

CLOSED_FORM_KINDS = ("homogeneous-box", "analytic")


class NoClosedFormError(ValueError):
    """The scene has no closed form (or no fp64 reference) here; the message says why."""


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


def optical_depth(scene: Any, surfaces: Surfaces | None = None) -> Array:
    """tau per pixel in closed form, (H, W), each chord ending at the first of `surfaces`."""
    volume = scene.volume
    if volume.kind not in CLOSED_FORM_KINDS:
        raise NoClosedFormError(
            f"volume.kind = {volume.kind!r}: closed forms exist for "
            + " and ".join(CLOSED_FORM_KINDS)
        )
    lo, hi = (np.array(corner, dtype=np.float64) for corner in volume.bounds)
    eye, d, hit, t_near, t_far = box_chords(
        scene.camera, scene.image.width, scene.image.height, lo, hi, surfaces
    )
    t0 = np.where(hit, t_near, 0.0)
    t1 = np.where(hit, t_far, 0.0)
    if volume.kind == "homogeneous-box":
        return volume.density * (t1 - t0)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    start = (eye - centre) / half
    rate = d / half
    return volume.density * _shape_depth(volume.shape, volume.width, start, rate, t0, t1)


def closed_form_image(scene: Any) -> npt.NDArray[np.float32]:
    """The exact RGBA image (H, W, 4) as the runner writes it (render.mode), with [geometry]'s
    surfaces ending the chords and its background image behind. The closed forms know no
    light: a scene with [lighting] is refused."""
    if scene.lighting is not None:
        raise NoClosedFormError(
            "the closed form has no [lighting]: it is the unlit medium alone; remove the table"
        )
    if (why := scene_unreadable(scene)) is not None:
        raise NoClosedFormError(why)
    surfaces, backdrop = scene_geometry(scene)
    tau = optical_depth(scene, surfaces).reshape(-1)
    state = np.zeros((len(tau), 4))
    if scene.render.mode != "absorption":  # constant emission colour: the integral is c (1 - T)
        state[:, :3] = -np.expm1(-tau)[:, None] * np.array(scene.volume.color)
    state[:, 3] = tau
    lo, hi = (np.array(corner, dtype=np.float64) for corner in scene.volume.bounds)
    view = View(
        camera=scene.camera, width=scene.image.width, height=scene.image.height, box_min=lo,
        box_max=hi, absorption=scene.render.mode == "absorption",
        background=tuple(scene.render.background), backdrop=backdrop,
    )  # fmt: skip
    image = composite(view, state).reshape(scene.image.height, scene.image.width, 4)
    return image.astype(np.float32)
