"""Independent oracles for the end-to-end tests: the pinhole ray of every pixel and the chord of
each ray through a box, written from the scene conventions (docs/job-format.md) and not from the
code under test (vkvol.cpu, runner/src/camera.cpp, ray_box.glsl): the camera from a look-at
rotation matrix, the chord by Liang-Barsky clipping of the ray against the box's six planes."""

from __future__ import annotations

import math
from collections.abc import Sequence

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


def chord(origin: Array, directions: Array, box_min: Sequence[float], box_max: Sequence[float]):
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
