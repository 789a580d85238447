"""OpenVDB files as their authors meant them: a grid renders as OpenVDB's own trilinear sampler
sees it (its active voxels, the background 0 everywhere else, faded to over one voxel on every
face), whatever its axis-aligned transform, mirroring ones included; a transform that is not
axis-aligned is refused, naming the file.

The reference is written here from OpenVDB's documented semantics (BoxSampler: trilinear over
the integer lattice of index space, voxel centres at integers, inactive voxels at the
background), integrated in fp64 in world space, never from the runner's box or padding."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from support.jobs import job_of, texture_image
from support.oracle import job_rays
from support.runner import RenderJob, run_runner
from support.volumes import openvdb_sample, openvdb_transmittance, write_vdb_grid

Array = npt.NDArray[np.float64]

N = 16  # active voxels per axis
INDEX_ORIGIN = (0, 8, -16)  # on OpenVDB's leaf boundaries (multiples of 8): the hard case
VOXEL = 0.04
DENSITY = 3.0
# World = index * VOXEL + TRANSLATE: the active voxels' centres span [-0.3, 0.3] on every axis.
TRANSLATE = np.array([-(o + (N - 1) / 2) * VOXEL for o in INDEX_ORIGIN])
STEPS, REFERENCE_STEPS = 1024, 2048


def values() -> npt.NDArray[np.float32]:
    """Voxel (INDEX_ORIGIN + (i, j, k)) = values()[i, j, k]: different along every axis, so that
    a mirrored read shows, and never 0, so that every voxel is active."""
    i, j, k = np.meshgrid(*(np.arange(N) / (N - 1),) * 3, indexing="ij")
    return (0.25 + 0.6 * i * (1.0 - 0.4 * j) + 0.15 * k * k).astype(np.float32)


def write_grid(path: Path, mirrored: tuple[bool, bool, bool]) -> Path:
    """The same world density, written with a scale of -VOXEL on the mirrored axes: there the
    voxel order is reversed and the translation moved so each voxel lands where it was."""
    data = values()
    matrix = np.zeros((4, 4))
    matrix[3, 3] = 1.0
    for axis, flip in enumerate(mirrored):
        if flip:
            data = np.flip(data, axis=axis)
            matrix[axis, axis] = -VOXEL
            matrix[3, axis] = TRANSLATE[axis] + VOXEL * (2 * INDEX_ORIGIN[axis] + N - 1)
        else:
            matrix[axis, axis] = VOXEL
            matrix[3, axis] = TRANSLATE[axis]
    return write_vdb_grid(path, np.ascontiguousarray(data), INDEX_ORIGIN, matrix.tolist())


def openvdb_density(points: Array) -> Array:
    """OpenVDB's sampler of the grid (its positive-scale form) at world points."""
    return openvdb_sample(values(), INDEX_ORIGIN, (VOXEL,) * 3, TRANSLATE, points)


def reference_transmittance(image: dict) -> Array:
    """Every pixel's transmittance through where OpenVDB's density can be non-zero: one voxel
    beyond the active voxels' centres."""
    eye, directions = job_rays(image)
    first_centre = TRANSLATE + np.array(INDEX_ORIGIN) * VOXEL
    lo, hi = first_centre - VOXEL, first_centre + N * VOXEL
    return openvdb_transmittance(eye, directions, DENSITY, openvdb_density, lo, hi, REFERENCE_STEPS)


def grid_image(runner: Path, vdb: Path) -> dict:
    info = run_runner("volume-info", vdb, runner=runner)
    assert info.returncode == 0, info.describe()
    bounds = json.loads(info.stdout)["world_bounds"]
    image = texture_image("grid", "grid", bounds)
    image["width"] = image["height"] = 48
    # Oblique, so rays graze every face of the grid, the min sides and the max sides.
    image["camera"] = {"eye": [0.55, 0.42, 0.9], "target": [0.0, 0.0, 0.0], "fov_y_deg": 50.0}
    image["volume"]["density"] = DENSITY
    image["render"]["steps"] = STEPS
    return image


@pytest.mark.parametrize(
    "mirrored",
    [(False, False, False), (True, False, False), (False, True, True), (True, True, True)],
    ids=["plain", "mirrored-x", "mirrored-yz", "mirrored-xyz"],
)
def test_a_grid_renders_as_openvdb_samples_it(
    runner: Path, render_job: RenderJob, tmp_path: Path, mirrored: tuple[bool, bool, bool]
) -> None:
    vdb = write_grid(tmp_path / "grid.vdb", mirrored)
    image = grid_image(runner, vdb)
    job = job_of(image, textures={"grid": {"path": str(vdb)}})
    got = render_job(job).pixels("grid")[..., 0].astype(np.float64)
    expected = reference_transmittance(image)
    assert (expected < 0.6).sum() > 200, "the grid absorbs"
    assert (expected == 1.0).sum() > 100, "some rays miss it"
    error = np.abs(got - expected)
    worst = np.unravel_index(np.argmax(error), error.shape)
    assert error.max() <= 1e-5, (
        f"max |T - T_openvdb| {error.max():.3g} at {worst} (got {got[worst]:.6f}, expected "
        f"{expected[worst]:.6f}); {np.count_nonzero(error > 1e-4)} pixels over 1e-5"
    )


def test_a_mirroring_transform_keeps_the_world_box(runner: Path, tmp_path: Path) -> None:
    # The box the runner renders: the data window OpenImageIO reads (whole voxels, which may
    # hold background voxels past the active ones) and one background voxel on every side; for
    # the mirrored grid, in world space, on the other side. Either holds all that OpenVDB's
    # sampler can see: one voxel beyond the active voxels' centres.
    first_centre = TRANSLATE + np.array(INDEX_ORIGIN) * VOXEL
    support = first_centre - VOXEL, first_centre + N * VOXEL
    for flags in [(False, False, False), (True, True, True)]:
        path = write_grid(tmp_path / f"{sum(flags)}.vdb", flags)
        info = run_runner("volume-info", path, runner=runner)
        assert info.returncode == 0, info.describe()
        described = json.loads(info.stdout)
        lo, hi = (np.array(corner) for corner in described["world_bounds"])
        assert np.all(lo <= support[0] - VOXEL / 2 + 1e-9), (flags, lo)
        assert np.all(hi >= support[1] + VOXEL / 2 - 1e-9), (flags, hi)
        np.testing.assert_allclose((hi - lo) / described["dims"], VOXEL)
        assert np.all(hi - lo <= (N + 4) * VOXEL + 1e-9), (flags, lo, hi)


def test_a_rotating_transform_is_refused_by_name(runner: Path, tmp_path: Path) -> None:
    c, s = np.cos(0.3), np.sin(0.3)
    rotation = [[VOXEL * c, VOXEL * s, 0, 0], [-VOXEL * s, VOXEL * c, 0, 0], [0, 0, VOXEL, 0],
                [0, 0, 0, 1]]  # fmt: skip
    vdb = write_vdb_grid(tmp_path / "turned.vdb", values(), INDEX_ORIGIN, rotation)
    info = run_runner("volume-info", vdb, runner=runner)
    assert info.returncode == 2, info.describe()
    assert f"{vdb}: the grid's transform rotates or shears" in info.stderr, info.stderr
