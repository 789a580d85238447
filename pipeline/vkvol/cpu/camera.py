"""The pinhole camera in fp64: the ray through the centre of every pixel, row 0 at the top.

Mirrors `vkvol_camera_ray` (shaders/include/camera.glsl) with the basis the runner builds
(runner/src/camera.cpp): forward from the eye to the target, right = forward x up, up =
right x forward, scaled by tan(fov_y / 2) and the aspect ratio.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


class PinholeCamera(Protocol):
    eye: list[float]
    target: list[float]
    up: list[float]
    fov_y_deg: float


def camera_rays(camera: PinholeCamera, width: int, height: int) -> tuple[Array, Array]:
    """The eye (3,) and the unit direction of every pixel's ray (height, width, 3)."""
    eye = np.array(camera.eye, dtype=np.float64)
    forward = np.array(camera.target, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.array(camera.up, dtype=np.float64))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_half = math.tan(math.radians(camera.fov_y_deg) / 2)
    i, j = np.meshgrid(np.arange(width), np.arange(height))
    u = (i + 0.5) / width
    v = (j + 0.5) / height
    d = (
        forward
        + ((2 * u - 1) * tan_half * width / height)[..., None] * right
        + ((1 - 2 * v) * tan_half)[..., None] * up
    )
    return eye, d / np.linalg.norm(d, axis=-1, keepdims=True)
