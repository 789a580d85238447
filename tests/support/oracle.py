"""The oracle of the device tests, independent of the code under test (vkvol.cpu,
runner/src/camera.cpp, ray_box.glsl): the pinhole ray of every pixel and the chord of each ray
through a box, written from the scene conventions (docs/job-format.md) alone. The camera is a
look-at rotation matrix, the chord Liang-Barsky clipping of the ray against the box's six planes;
on top of them, the closed forms the tests compare renders with."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


def pixel_rays(
    eye: Sequence[float],
    target: Sequence[float],
    up: Sequence[float],
    fov_y_deg: float,
    width: int,
    height: int,
) -> tuple[Array, Array]:
    """The eye (3,) and the unit ray direction (height, width, 3) through each pixel centre,
    row 0 at the top: camera space x right, y up, z backwards, rotated into the world."""
    origin = np.asarray(eye, dtype=np.float64)
    backwards = origin - np.asarray(target, dtype=np.float64)
    backwards /= math.sqrt(float(backwards @ backwards))
    right = np.cross(np.asarray(up, dtype=np.float64), backwards)
    right /= math.sqrt(float(right @ right))
    rotation = np.column_stack([right, np.cross(backwards, right), backwards])
    half_height = math.tan(math.radians(fov_y_deg) / 2)
    half_width = half_height * width / height
    xs = ((np.arange(width) + 0.5) / width * 2 - 1) * half_width
    ys = (1 - (np.arange(height) + 0.5) / height * 2) * half_height
    camera = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None], -1.0), axis=-1)
    directions = camera @ rotation.T
    return origin, directions / np.linalg.norm(directions, axis=-1, keepdims=True)


def scene_rays(scene: object) -> tuple[Array, Array]:
    """pixel_rays of a validated vkvol scene."""
    camera, image = scene.camera, scene.image  # type: ignore[attr-defined]
    return pixel_rays(
        camera.eye, camera.target, camera.up, camera.fov_y_deg, image.width, image.height
    )


def chord(
    origin: Array, directions: Array, box_min: Sequence[float], box_max: Sequence[float]
) -> tuple[Array, Array]:
    """(t_enter, t_exit) of each ray in the closed box for t >= 0; t_exit <= t_enter where the
    ray misses (or only touches it). Liang-Barsky: the ray is inside every slab between the
    planes it crosses."""
    lo, hi = np.asarray(box_min, dtype=np.float64), np.asarray(box_max, dtype=np.float64)
    shape = directions.shape[:-1]
    t_enter, t_exit = np.zeros(shape), np.full(shape, np.inf)
    origin = np.broadcast_to(origin, directions.shape)
    for axis in range(3):
        o, d = origin[..., axis], directions[..., axis]
        for p, q in ((-d, o - lo[axis]), (d, hi[axis] - o)):
            with np.errstate(divide="ignore", invalid="ignore"):
                t = q / p
            t_enter = np.where(p < 0, np.maximum(t_enter, t), t_enter)
            t_exit = np.where(p > 0, np.minimum(t_exit, t), t_exit)
            t_exit = np.where((p == 0) & (q < 0), -np.inf, t_exit)  # parallel and outside
    return t_enter, t_exit


def chord_length(
    origin: Array, directions: Array, box_min: Sequence[float], box_max: Sequence[float]
) -> Array:
    t_enter, t_exit = chord(origin, directions, box_min, box_max)
    return np.maximum(t_exit - t_enter, 0.0)


def job_rays(image: Mapping[str, Any]) -> tuple[Array, Array]:
    """pixel_rays of a job's image (docs/job-format.md: `camera.up` defaults to +y)."""
    camera = image["camera"]
    return pixel_rays(
        camera["eye"],
        camera["target"],
        camera.get("up", [0.0, 1.0, 0.0]),
        camera["fov_y_deg"],
        image["width"],
        image["height"],
    )


def sphere_chord(
    origin: Array, directions: Array, centre: Sequence[float], radius: float
) -> tuple[Array, Array]:
    """The chord length of each ray (from outside) through a sphere, and the ray's closest
    approach to the centre."""
    offset = np.asarray(centre, dtype=np.float64) - origin
    along = directions @ offset
    closest = np.sqrt(np.maximum(offset @ offset - along**2, 0.0))
    return 2 * np.sqrt(np.maximum(radius**2 - closest**2, 0.0)), closest


# Gauss-Legendre on [-1, 1]: exact for polynomials of degree < 2 x 64, and for the smooth
# Gaussian along a chord a few widths long good to far below fp32.
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(64)


def analytic_optical_depth(
    shape: str,
    density: float,
    width: float,
    origin: Array,
    directions: Array,
    box_min: Sequence[float],
    box_max: Sequence[float],
) -> Array:
    """tau per ray through the analytic media of shaders/include/vkvol_interface.h (s(u) in box
    coordinates u in [-1, 1]^3, extinction density x s): the smooth shapes by quadrature over the
    chord, the sphere (the ellipsoid inscribed in the box) and the step edge as the length of the
    chord's part inside them."""
    lo, hi = np.asarray(box_min, dtype=np.float64), np.asarray(box_max, dtype=np.float64)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    t_enter, t_exit = chord(origin, directions, lo, hi)
    t_exit = np.maximum(t_exit, t_enter)  # a miss: an empty chord
    start = (np.asarray(origin, dtype=np.float64) - centre) / half  # u at t = 0
    rate = directions / half  # du/dt
    if shape in ("linear-ramp", "quadratic-ramp", "gaussian"):
        mid, span = (t_enter + t_exit) / 2, (t_exit - t_enter) / 2
        t = mid[..., None] + span[..., None] * _NODES  # (..., nodes)
        u = start + t[..., None] * rate[..., None, :]
        if shape == "linear-ramp":
            s = 0.5 * (1 + u[..., 0])
        elif shape == "quadratic-ramp":
            s = u[..., 0] ** 2
        else:
            s = np.exp(-np.sum(u * u, axis=-1) / (2 * width**2))
        return density * span * (s @ _WEIGHTS)
    if shape == "sphere":  # |start + t rate|^2 <= 1 between the roots of a t^2 + b t + c = 0
        a = np.sum(rate * rate, axis=-1)
        b = 2 * (rate @ start)
        c = float(start @ start) - 1
        disc = b * b - 4 * a * c
        root = np.sqrt(np.maximum(disc, 0.0))
        inside = np.minimum((-b + root) / (2 * a), t_exit) - np.maximum(
            (-b - root) / (2 * a), t_enter
        )
        return density * np.where(disc > 0, np.maximum(inside, 0.0), 0.0)
    if shape == "step-edge":  # u.x > 0 beyond (or before) t = -start.x / rate.x
        ux, vx = start[0], rate[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            crossing = -ux / vx
        low = np.where(vx > 0, np.maximum(t_enter, crossing), t_enter)
        high = np.where(vx < 0, np.minimum(t_exit, crossing), t_exit)
        length = np.where(vx == 0, np.where(ux > 0, t_exit - t_enter, 0.0), high - low)
        return density * np.maximum(length, 0.0)
    raise ValueError(f"no closed form for the shape {shape!r}")


def absorbing_box_image(
    eye: Sequence[float], target: Sequence[float], up: Sequence[float], fov_y_deg: float,
    width: int, height: int, bounds: Sequence[Sequence[float]], density: float,
    background: Sequence[float],
) -> tuple[Array, Array]:  # fmt: skip
    """A homogeneous absorbing box's image in absorption mode, rgb = T x background and alpha
    = 1 - T with T = exp(-density x chord), and the signed overlap t_exit - t_enter of each ray
    (its chord where positive; by how much it misses where negative)."""
    origin, directions = pixel_rays(eye, target, up, fov_y_deg, width, height)
    t_enter, t_exit = chord(origin, directions, bounds[0], bounds[1])
    overlap = t_exit - t_enter
    transmittance = np.exp(-density * np.maximum(0.0, overlap))
    expected = np.empty((height, width, 4))
    expected[..., :3] = transmittance[..., None] * np.asarray(background[:3], dtype=np.float64)
    expected[..., 3] = 1.0 - transmittance
    return expected, overlap


def transmittance_error(
    pixels: npt.NDArray[np.float32], expected: Array, rgb_relative: float, alpha_absolute: float
) -> str | None:
    """None when the image has the expected shape, every value is finite, rgb is within
    `rgb_relative` of the expected and alpha within `alpha_absolute`; else what is not."""
    if pixels.shape != expected.shape:
        return f"image {pixels.shape}, expected {expected.shape}"
    got = pixels.astype(np.float64)
    if not np.all(np.isfinite(got)):
        return f"{np.count_nonzero(~np.isfinite(got))} values are not finite"
    rgb = np.abs(got[..., :3] - expected[..., :3]) / expected[..., :3]
    alpha = np.abs(got[..., 3] - expected[..., 3])
    if rgb.max() <= rgb_relative and alpha.max() <= alpha_absolute:
        return None
    worst = tuple(int(x) for x in np.unravel_index(np.argmax(rgb), rgb.shape))
    worst_alpha = tuple(int(x) for x in np.unravel_index(np.argmax(alpha), alpha.shape))
    return (
        f"rgb relative error {rgb.max():.3g} at (row, col, channel) {worst}: got "
        f"{got[worst]:.9g}, expected {expected[worst]:.9g}; "
        f"{np.count_nonzero(rgb.max(axis=-1) > rgb_relative)} pixels over {rgb_relative:g}. "
        f"Alpha error {alpha.max():.3g} at (row, col) {worst_alpha}: got "
        f"{got[worst_alpha][3]:.9g}, expected {expected[worst_alpha][3]:.9g}; "
        f"{np.count_nonzero(alpha > alpha_absolute)} pixels over {alpha_absolute:g}"
    )
