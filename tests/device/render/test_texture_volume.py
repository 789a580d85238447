"""Static 3D textures rendered: an OpenVDB fog sphere written by OpenVDB's own Python bindings
renders in absorption mode within 1e-4 of its voxels' trilinear reconstruction on every pixel
(and within the stated voxelisation error of the sharp sphere); constant .raw volumes of every
voxel type and a TIFF stack are the homogeneous box."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tifffile
from support.jobs import job_of, texture_image
from support.oracle import chord_length, job_rays, sphere_chord
from support.runner import RenderJob, run_runner
from support.volumes import (
    fog_sphere,
    openvdb_sample,
    openvdb_transmittance,
    write_fog_sphere_vdb,
)

RADIUS = 0.8
DENSITY = 1.7


def sphere_reference(image: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """fp64 transmittance through the sharp sphere, and each ray's closest approach to 0."""
    eye, directions = job_rays(image)
    length, closest = sphere_chord(eye, directions, [0.0, 0.0, 0.0], RADIUS)
    return np.exp(-DENSITY * length), closest


def test_openvdb_fog_sphere_is_its_voxels_trilinear_reconstruction(
    runner: Path, render_job: RenderJob, tmp_path: Path
) -> None:
    n = 128
    vdb = tmp_path / "sphere.vdb"
    write_fog_sphere_vdb(vdb, n, RADIUS)
    info = run_runner("volume-info", vdb, runner=runner)
    assert info.returncode == 0, info.describe()
    described = json.loads(info.stdout)
    assert described["description"] == "openvdb grid density"
    bounds = described["world_bounds"]
    # The data window is aligned to OpenVDB's leaf nodes: it covers the sphere, in whole voxels.
    size = np.subtract(bounds[1], bounds[0])
    assert np.allclose(size / described["dims"], 2.0 / n)
    assert np.all(np.array(bounds[0]) < -RADIUS) and np.all(np.array(bounds[1]) > RADIUS)
    image = texture_image("sphere", "sphere", bounds)
    image["width"] = image["height"] = 64
    job = job_of(image, textures={"sphere": {"path": str(vdb)}})
    got = render_job(job).pixels("sphere")[..., 0].astype(np.float64)

    # What the renderer is meant to compute: the voxels' own trilinear reconstruction (OpenVDB's
    # sampler), integrated in fp64. Measured on lavapipe: 4.6e-5 at most, 8e-7 on average.
    h = 2.0 / n
    eye, directions = job_rays(image)
    voxels = fog_sphere(n, RADIUS)
    expected = openvdb_transmittance(
        eye, directions, DENSITY,
        lambda p: openvdb_sample(voxels, (0, 0, 0), (h,) * 3, (-1 + h / 2,) * 3, p),
        np.full(3, -1.0), np.full(3, 1.0), 1024,
    )  # fmt: skip
    assert (expected < 0.2).sum() > 500
    error = np.abs(got - expected)
    assert error.max() < 1e-4, (error.max(), np.count_nonzero(error > 1e-4))

    # A model of the voxelisation's error, not of the renderer's: against the sharp sphere the
    # voxels stand for, trilinear reconstruction of the two-voxel ramp adds about
    # (h^2 / 12) laplacian(f) to the density, which runs along chords near the silhouette.
    # Measured on lavapipe (64 x 64): 0.15 within 2 voxels of the silhouette (rays that graze
    # the ramp outside the sharp surface), 6.1e-3 from 2 to 6 voxels, 1.3e-3 to 9.6 voxels,
    # 7.1e-4 beyond 9.6 voxels (0.15), 2.5e-4 beyond 19 voxels.
    sharp, closest = sphere_reference(image)
    away = np.abs(closest - RADIUS) > 0.15
    assert (closest < RADIUS - 0.15).sum() > 400
    assert np.abs(got - sharp)[away].max() < 1e-3


BOX = [[-0.9, -0.8, -0.7], [0.9, 0.8, 0.7]]


def box_transmittance() -> np.ndarray:
    """fp64 exp(-density * chord) through BOX from the test camera (the oracle's)."""
    eye, directions = job_rays(texture_image("rays", "c", BOX))
    return np.exp(-DENSITY * chord_length(eye, directions, *BOX))


def render_constant(render_job: RenderJob, texture: dict[str, Any]) -> None:
    """A constant full-scale volume in a box is the homogeneous box: T = exp(-density * chord)."""
    job = job_of(texture_image("c", "c", BOX), textures={"c": texture})
    got = render_job(job).pixels("c")[..., 0]
    expected = box_transmittance()
    assert (expected < 0.5).sum() > 100
    assert np.max(np.abs(got - expected) / expected) < 1e-5


@pytest.mark.parametrize("voxel_type,dtype", [("u8", np.uint8), ("u16", np.uint16), ("f32", "<f4")])
def test_raw_volumes_load_with_their_dimensions(
    render_job: RenderJob, tmp_path: Path, voxel_type: str, dtype: Any
) -> None:
    dims = (5, 4, 3)
    full = 1.0 if voxel_type == "f32" else np.iinfo(dtype).max
    raw = tmp_path / "constant.raw"
    np.full(dims[::-1], full, dtype=dtype).tofile(raw)  # x fastest
    render_constant(render_job, {"path": str(raw), "dims": list(dims), "type": voxel_type})


def test_tiff_stacks_load_as_volumes(render_job: RenderJob, tmp_path: Path) -> None:
    stack = tmp_path / "constant.tif"
    tifffile.imwrite(stack, np.ones((3, 4, 5), dtype=np.float32), photometric="minisblack")
    render_constant(render_job, {"path": str(stack)})
