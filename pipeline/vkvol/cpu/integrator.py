"""The front-to-back emission-absorption march in fp64 (shaders/include/march.glsl with the
per-segment formula of integrate.glsl), and its convergence by step doubling.

Each pixel's chord through the box is cut into `steps` equal intervals sampled at their
midpoints; a segment of optical depth s adds T (1 - exp(-s)) colour and T becomes T exp(-s),
with 1 - exp(-s) taken as -expm1(-s) so that thin media keep their opacity.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .camera import PinholeCamera, camera_rays
from .slab import intersect_box

Array = npt.NDArray[np.float64]
# Extinction (N,) and emitted colour (N, 3) at world points (N, 3).
VolumeFunction = Callable[[Array], tuple[Array, Array]]


@dataclass(frozen=True)
class View:
    """What a march needs of the scene besides the volume function."""

    camera: PinholeCamera
    width: int
    height: int
    box_min: Array
    box_max: Array
    absorption: bool  # render.mode = "absorption": rgb = T x background
    background: tuple[float, float, float]


def march(view: View, volume: VolumeFunction, steps: int) -> Array:
    """The (H, W, 4) image the runner writes, marched in fp64 at `steps` samples per ray."""
    eye, d = camera_rays(view.camera, view.width, view.height)
    hit, t_near, t_far = intersect_box(eye, d, view.box_min, view.box_max)
    span = np.where(hit, t_far - t_near, 0.0).reshape(-1)
    crossing = span > 0
    # Only the rays that cross the box are marched, packed once.
    state = march_rays(
        eye, d.reshape(-1, 3)[crossing], t_near.reshape(-1)[crossing], span[crossing], steps, volume
    )
    radiance, depth = state[:, :3], state[:, 3]
    total = np.zeros(view.height * view.width)
    total[crossing] = depth
    image = np.zeros((view.height * view.width, 4))
    if view.absorption:
        image[:, :3] = np.exp(-total)[:, None] * np.array(view.background)
    else:
        image[crossing, :3] = radiance
    image[:, 3] = -np.expm1(-total)
    return image.reshape(view.height, view.width, 4)


def march_rays(
    eye: Array, dirs: Array, t_start: Array, span: Array, steps: int, volume: VolumeFunction
) -> Array:
    """(N, 4): each ray's emitted light (premultiplied rgb) and optical depth over its chord
    `span` from `t_start`, at `steps` midpoint samples."""
    dt = span / steps
    radiance = np.zeros((len(dt), 3))
    depth = np.zeros(len(dt))
    for k in range(steps):
        t = t_start + (k + 0.5) * dt
        sigma, colour = volume(eye + t[:, None] * dirs)
        segment = sigma * dt
        radiance += (np.exp(-depth) * -np.expm1(-segment))[:, None] * colour
        depth += segment
    return np.concatenate([radiance, depth[:, None]], axis=1)


@dataclass
class Converged:
    image: Array
    steps: int
    change: float  # max abs change of the last doubling: the stated tolerance was met


def converge(
    render: Callable[[int], Array], tolerance: float, start: int = 64, max_steps: int = 4096
) -> Converged:
    """`render(steps)` with the steps doubled from `start` until no channel of any pixel changes
    by more than `tolerance` (the midpoint rule converges as h^2, so the last image is then
    within about tolerance / 3 of the limit), or until `max_steps`."""
    steps = start
    previous = render(steps)
    while True:
        steps *= 2
        current = render(steps)
        change = float(np.max(np.abs(current - previous)))
        if change <= tolerance or steps >= max_steps:
            return Converged(current, steps, change)
        previous = current
