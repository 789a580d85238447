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
from .geometry import Surfaces, surface_distance
from .slab import intersect_box

Array = npt.NDArray[np.float64]
# Extinction (N,) and emitted colour (N, 3) at world points (N, 3).
VolumeFunction = Callable[[Array], tuple[Array, Array]]


# Below this transmittance from the eye a sample's shadow ray is not marched (its light taken
# as unshadowed): everything behind such a sample adds at most SHADOW_CUTOFF x albedo x the
# light's colour to its pixel.
SHADOW_CUTOFF = 1e-7
# Shadow samples evaluated per call of the volume function (bounds the memory of one call).
SHADOW_SAMPLES_PER_CALL = 1 << 18


@dataclass(frozen=True)
class Lighting:
    """Single scattering of a directional light (`vkvol_source` in march.glsl): each sample
    sends its emission plus albedo x (ambient + colour x the light's transmittance to it), the
    transmittance marched towards the light through the box when `shadows` is on, times
    Lambert's term of the baked gradients when the volume has them."""

    direction: Array  # unit, towards the light
    color: Array
    ambient: float
    albedo: float
    shadows: bool
    box_min: Array
    box_max: Array
    # Lambert's term at points (N, 3) from baked gradients (`vkvol_diffuse`), or None.
    diffuse: Callable[[Array], Array] | None = None

    def shadow_steps(self, steps: int) -> int:
        """The shadow ray's midpoint samples at `steps` samples per eye ray: refined with them,
        so that step doubling converges both."""
        return max(steps // 2, 4)

    def source(
        self, points: Array, sigma: Array, colour: Array, volume: VolumeFunction, steps: int,
        transmittance: Array,
    ) -> Array:  # fmt: skip
        """The light each sample sends towards the eye per unit opacity, (N, 3)."""
        light = np.ones(len(points))
        if self.shadows:
            marched = np.flatnonzero((sigma > 0) & (transmittance > SHADOW_CUTOFF))
            light[marched] = self.light_transmittance(points[marched], volume, steps)
        if self.diffuse is not None:
            light *= self.diffuse(points)
        return colour + self.albedo * (self.ambient + light[:, None] * self.color)

    def light_transmittance(self, points: Array, volume: VolumeFunction, steps: int) -> Array:
        """exp(-optical depth) from each point (inside the box) to the light, by midpoint
        samples over the segment to where the light's ray leaves the box."""
        if len(points) == 0:
            return np.zeros(0)
        hit, t_near, t_far = intersect_box(points, self.direction, self.box_min, self.box_max)
        span = np.where(hit, t_far - t_near, 0.0)
        count = self.shadow_steps(steps)
        ds = span / count
        depth = np.zeros(len(points))
        offsets = (np.arange(count) + 0.5)[None, :]
        # Every sample of a group of shadow rays in one call of the volume function (a call per
        # shadow step cost more in numpy's per-call overhead than in the samples).
        group = max(1, SHADOW_SAMPLES_PER_CALL // count)
        for start in range(0, len(points), group):
            rows = slice(start, start + group)
            t = t_near[rows, None] + offsets * ds[rows, None]  # (n, count)
            where = points[rows, None, :] + t[..., None] * self.direction
            sigma, _ = volume(where.reshape(-1, 3))
            depth[rows] = sigma.reshape(t.shape).sum(axis=1) * ds[rows]
        return np.exp(-depth)


@dataclass(frozen=True)
class View:
    """What a march needs of the scene besides the volume function."""

    camera: PinholeCamera
    width: int
    height: int
    box_min: Array
    box_max: Array
    absorption: bool  # render.mode = "absorption": rgb = T x background
    background: tuple[float, ...]  # render.background: rgb (and alpha)
    lighting: Lighting | None = None
    surfaces: Surfaces | None = None  # opaque geometry that ends the eye rays
    backdrop: Array | None = None  # (H, W, 4): a background image instead of `background`


def box_chords(
    camera: PinholeCamera, width: int, height: int, box_min: Array, box_max: Array,
    surfaces: Surfaces | None = None,
) -> tuple[Array, Array, npt.NDArray[np.bool_], Array, Array]:  # fmt: skip
    """The eye, every pixel's unit direction (H, W, 3), whether its ray has a chord in the box
    before the first opaque surface (`vkvol_march`'s `hit`), and the chord's ends."""
    eye, d = camera_rays(camera, width, height)
    hit, t_near, t_far = intersect_box(eye, d, box_min, box_max)
    if surfaces is not None:  # the chord ends at the first opaque surface
        forward = np.asarray(camera.target, dtype=np.float64) - eye
        cut = surface_distance(surfaces, eye, d, forward / np.linalg.norm(forward))
        t_far = np.minimum(t_far, cut)
    return eye, d, hit & (t_far > t_near), t_near, t_far


def ray_chords(view: View) -> tuple[Array, Array, Array, Array]:
    """The eye, every pixel's unit direction (H*W, 3), where it enters the box and the chord it
    marches there: 0 where it misses the box or a surface is in front of it, else cut at the
    first surface."""
    eye, d, hit, t_near, t_far = box_chords(
        view.camera, view.width, view.height, view.box_min, view.box_max, view.surfaces
    )
    span = np.where(hit, t_far - t_near, 0.0)
    return eye, d.reshape(-1, 3), t_near.reshape(-1), span.reshape(-1)


def composite(
    view: View, state: Array, pixels: npt.NDArray[np.int64] | slice = slice(None)
) -> Array:
    """The RGBA the runner writes for march states (N, 4) (premultiplied rgb, optical depth) of
    the image's `pixels` (`vkvol_march`'s end): in absorption mode T x the background; else the
    emission, over the background image when there is one."""
    depth = state[:, 3]
    transmittance = np.exp(-depth)
    out = np.empty_like(state)
    out[:, 3] = -np.expm1(-depth)
    if view.absorption or view.backdrop is not None:
        if view.backdrop is not None:
            background = view.backdrop.reshape(-1, 4)[pixels]
        else:
            background = np.asarray(view.background[:3], dtype=np.float64)[None, :]
        out[:, :3] = transmittance[:, None] * background[:, :3]
        if not view.absorption:  # the premultiplied volume over the background image
            out[:, :3] += state[:, :3]
            out[:, 3] = 1.0 - transmittance * (1.0 - background[:, 3])
    else:
        out[:, :3] = state[:, :3]
    return out


def march(view: View, volume: VolumeFunction, steps: int) -> Array:
    """The (H, W, 4) image the runner writes, marched in fp64 at `steps` samples per ray."""
    eye, d, t_near, span = ray_chords(view)
    crossing = span > 0
    # Only the rays that cross the box are marched, packed once.
    state = np.zeros((view.height * view.width, 4))
    state[crossing] = march_rays(
        eye, d[crossing], t_near[crossing], span[crossing], steps, volume, view.lighting
    )
    return composite(view, state).reshape(view.height, view.width, 4)


def march_rays(
    eye: Array, dirs: Array, t_start: Array, span: Array, steps: int, volume: VolumeFunction,
    lighting: Lighting | None = None,
) -> Array:  # fmt: skip
    """(N, 4): each ray's emitted (and, with `lighting`, scattered) light, premultiplied rgb,
    and optical depth over its chord `span` from `t_start`, at `steps` midpoint samples."""
    dt = span / steps
    radiance = np.zeros((len(dt), 3))
    depth = np.zeros(len(dt))
    for k in range(steps):
        t = t_start + (k + 0.5) * dt
        points = eye + t[:, None] * dirs
        sigma, colour = volume(points)
        transmittance = np.exp(-depth)
        if lighting is not None:
            colour = lighting.source(points, sigma, colour, volume, steps, transmittance)
        segment = sigma * dt
        radiance += (transmittance * -np.expm1(-segment))[:, None] * colour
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
