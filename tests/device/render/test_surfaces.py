"""Volumes meet opaque geometry: analytic planes and boxes, or a depth image, end each ray at
the surface (the integral truncated there, for every technique), and the volume composites over
a background image."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from support.images import write_exr
from support.jobs import image_spec, job_of
from support.oracle import chord, job_rays
from support.runner import RenderJob

BOX_MIN = np.array([-1.0, -0.7, -0.8])
BOX_MAX = np.array([1.1, 0.9, 0.6])
DENSITY = 1.3
W, H = 64, 48
EYE = np.array([2.6, 1.4, 3.3])
TARGET = np.array([0.05, 0.1, -0.1])


def image(name: str, technique: str, **changes: Any) -> dict[str, Any]:
    """The box in absorption mode over a coloured background, seen from EYE."""
    spec = image_spec(
        name,
        technique=technique,
        width=W,
        height=H,
        camera={"eye": EYE.tolist(), "target": TARGET.tolist(), "fov_y_deg": 50.0},
        volume={"bounds_min": BOX_MIN.tolist(), "bounds_max": BOX_MAX.tolist(), "density": DENSITY},
        render={"steps": 64, "mode": "absorption", "background": [1.0, 0.8, 0.6, 1.0]},
    )
    for key, value in changes.items():
        spec[key] = {**spec.get(key, {}), **value} if isinstance(value, dict) else value
    return spec


def rays() -> npt.NDArray[np.float64]:
    """Each pixel's unit ray direction (the oracle's)."""
    _, directions = job_rays(image("rays", "compute"))
    return directions


def box_interval(
    d: npt.NDArray[np.float64], lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(t_enter, t_exit) through a box from EYE; t_exit < t_enter where the ray misses."""
    return chord(EYE, d, lo, hi)


def truncated_transmittance(t_surface: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    t_near, t_far = box_interval(rays(), BOX_MIN, BOX_MAX)
    return np.exp(-DENSITY * np.maximum(np.minimum(t_far, t_surface) - t_near, 0.0))


def plane_distance(normal: npt.NDArray[np.float64], offset: float) -> npt.NDArray[np.float64]:
    """Where each ray meets the plane n.p + offset = 0 from its free side (inf: never)."""
    d = rays()
    side = normal @ EYE + offset
    rate = d @ normal
    with np.errstate(divide="ignore"):
        return np.where(rate < 0, side / -rate, np.inf)


@pytest.mark.parametrize("technique", ["compute", "fragment", "slices"])
def test_a_plane_cutting_the_box_gives_the_truncated_integral(
    render_job: RenderJob, technique: str
) -> None:
    normal = np.array([0.2, 1.0, -0.1])
    normal /= np.linalg.norm(normal)
    offset = 0.1  # the floor n.p + 0.1 = 0 cuts the box below its middle
    steps = 2048 if technique == "slices" else 64
    spec = image(
        "cut",
        technique,
        surfaces={"planes": [[*normal, offset]]},
        render={"steps": steps},
    )
    spec["shader"]["defines"]["VKVOL_FEATURE_SURFACES"] = "1"
    pixels = render_job(job_of(spec)).all_pixels()
    expected = truncated_transmittance(plane_distance(normal, offset))
    full = truncated_transmittance(np.full((H, W), np.inf))
    assert (np.abs(expected - full) > 0.05).sum() > 200  # the plane cuts many rays
    got = pixels["cut"][..., 0]
    if technique == "slices":
        # The slices end where a slice falls behind the surface: within a spacing of the cut.
        assert np.mean(np.abs(got - expected)) < 2e-3
    else:
        assert np.max(np.abs(got - expected) / expected) < 1e-5


def test_an_opaque_box_and_a_depth_image_end_the_rays(
    render_job: RenderJob, tmp_path: Path
) -> None:
    blocker_lo, blocker_hi = np.array([-0.3, -0.2, -0.2]), np.array([0.3, 0.4, 0.3])
    boxed = image(
        "boxed",
        "compute",
        surfaces={"boxes": [[blocker_lo.tolist(), blocker_hi.tolist()]]},
    )
    boxed["shader"]["defines"]["VKVOL_FEATURE_SURFACES"] = "1"
    # The same cut as a depth image: view depth (along the view direction) of the plane y = 0.
    d = rays()
    forward = (TARGET - EYE) / np.linalg.norm(TARGET - EYE)
    plane_t = plane_distance(np.array([0.0, 1.0, 0.0]), 0.0)
    depth = np.where(np.isfinite(plane_t), plane_t * (d @ forward), 0.0).astype(np.float32)
    depth_path = tmp_path / "depth.exr"
    write_exr(depth_path, {"Z": depth})
    depthed = image("depthed", "compute", depth_image=str(depth_path))
    depthed["shader"]["defines"]["VKVOL_FEATURE_DEPTH_IMAGE"] = "1"
    pixels = render_job(job_of(boxed, depthed)).all_pixels()

    blocker_near, blocker_far = box_interval(d, blocker_lo, blocker_hi)
    blocked = np.where(blocker_far >= blocker_near, blocker_near, np.inf)
    expected = truncated_transmittance(blocked)
    assert np.max(np.abs(pixels["boxed"][..., 0] - expected) / expected) < 1e-5
    assert (np.isfinite(blocked) & (expected > truncated_transmittance(np.inf + blocked))).any()

    expected = truncated_transmittance(plane_t)
    assert np.max(np.abs(pixels["depthed"][..., 0] - expected) / expected) < 1e-4


def test_the_volume_composites_over_a_background_image(
    render_job: RenderJob, tmp_path: Path
) -> None:
    rng = np.random.default_rng(7)
    background = rng.uniform(0.0, 1.0, size=(H, W, 4)).astype(np.float32)
    background[..., 3] = 1.0
    path = tmp_path / "background.exr"
    write_exr(path, background)
    layer = image("layer", "compute", render={"mode": "emission-absorption"})
    layer["volume"]["color"] = [0.9, 0.5, 0.2]
    over = image(
        "over",
        "compute",
        render={"mode": "emission-absorption"},
        background_image=str(path),
    )
    over["volume"]["color"] = [0.9, 0.5, 0.2]
    over["shader"]["defines"]["VKVOL_FEATURE_BACKGROUND_IMAGE"] = "1"
    pixels = render_job(job_of(layer, over)).all_pixels()
    volume, composite = pixels["layer"], pixels["over"]
    transmittance = 1.0 - volume[..., 3:4]
    assert np.allclose(
        composite[..., :3], volume[..., :3] + transmittance * background[..., :3], atol=2e-6
    )
    assert np.allclose(composite[..., 3], 1.0)
