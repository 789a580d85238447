"""Volume files for the tests, written by OpenVDB's own Python bindings (tests/tools), and the
fog sphere they hold."""

from __future__ import annotations

import json
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .oracle import chord
from .paths import SYSTEM_PYTHON, TOOLS

Array = npt.NDArray[np.float64]


def fog_sphere(voxels: int, radius: float, ramp_voxels: float = 2.0) -> npt.NDArray[np.float32]:
    """A sphere of `radius` on voxels^3 voxels across [-1, 1]^3 (centres at -1 + (i + 0.5) h,
    h = 2 / voxels), array[i, j, k] = voxel (i, j, k). The density falls from 1 to 0 across
    `ramp_voxels` voxels centred on the surface, as smoothstep(x) of
    x = clamp(0.5 - (r - radius) / width, 0, 1): a ramp point-symmetric about the surface keeps
    every chord's optical depth that of the sharp sphere to second order in the width."""
    h = 2.0 / voxels
    centres = -1.0 + (np.arange(voxels) + 0.5) * h
    x, y, z = np.meshgrid(centres, centres, centres, indexing="ij")
    r = np.sqrt(x * x + y * y + z * z)
    s = np.clip(0.5 - (r - radius) / (ramp_voxels * h), 0.0, 1.0)
    return (s * s * (3.0 - 2.0 * s)).astype(np.float32)


def fog_sphere_transform(voxels: int) -> list[list[float]]:
    """Index to world of `fog_sphere`: world = index * h + (-1 + h / 2), so index i's centre is
    at -1 + (i + 0.5) h (OpenVDB's matrix, acting on row vectors)."""
    h = 2.0 / voxels
    offset = -1.0 + 0.5 * h
    return [[h, 0, 0, 0], [0, h, 0, 0], [0, 0, h, 0], [offset, offset, offset, 1]]


def write_vdb_grid(
    path: Path, values: npt.NDArray[np.float32], index_origin: Sequence[int],
    index_to_world: Sequence[Sequence[float]],
) -> Path:  # fmt: skip
    """An OpenVDB fog volume of `values` (array[i, j, k] is voxel index_origin + (i, j, k)) with
    the index-to-world matrix `index_to_world` (rows; OpenVDB's, acting on row vectors), written
    by tests/tools/write_vdb_grid.py under Debian's Python."""
    values_path = path.with_suffix(".npy")
    spec_path = path.with_suffix(".json")
    np.save(values_path, np.asarray(values, dtype=np.float32))
    spec = {"index_origin": list(index_origin), "index_to_world": [list(r) for r in index_to_world]}
    spec_path.write_text(json.dumps(spec), encoding="utf-8")
    writer = TOOLS / "write_vdb_grid.py"
    subprocess.run(
        [SYSTEM_PYTHON, str(writer), str(path), str(values_path), str(spec_path)], check=True
    )
    return path


def write_fog_sphere_vdb(path: Path, voxels: int, radius: float) -> Path:
    """`fog_sphere` as an OpenVDB fog volume across [-1, 1]^3, its surface a two-voxel ramp."""
    return write_vdb_grid(path, fog_sphere(voxels, radius), (0, 0, 0), fog_sphere_transform(voxels))


def openvdb_sample(
    values: npt.NDArray[np.float32], index_origin: Sequence[int], voxel: Sequence[float],
    translate: Sequence[float], points: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:  # fmt: skip
    """OpenVDB's trilinear sampler (BoxSampler) of a grid at world points (N, 3), written from
    its documented semantics: world = index * voxel + translate per axis (voxel > 0), voxel
    centres at integer index coordinates, trilinear over that lattice, and the background (0) at
    every voxel outside `values` (array[i, j, k] = voxel index_origin + (i, j, k))."""
    lattice = np.zeros(np.array(values.shape) + 4)  # two background voxels all round
    lattice[2:-2, 2:-2, 2:-2] = values
    q = (points - np.asarray(translate)) / np.asarray(voxel) - np.asarray(index_origin) + 2
    inside = np.all((q >= 0) & (q < np.array(values.shape) + 3), axis=1)
    q = np.where(inside[:, None], q, 0.0)
    base = np.floor(q).astype(int)
    f = q - base
    total = np.zeros(len(points))
    for corner in range(8):
        offset = np.array([(corner >> axis) & 1 for axis in range(3)])
        weight = np.prod(np.where(offset == 1, f, 1.0 - f), axis=1)
        index = base + offset
        total += weight * lattice[index[:, 0], index[:, 1], index[:, 2]]
    return np.where(inside, total, 0.0)


def openvdb_transmittance(
    eye: npt.NDArray[np.float64], directions: npt.NDArray[np.float64], density: float,
    sample: Callable[[Array], Array], lo: Array, hi: Array, steps: int,
) -> npt.NDArray[np.float64]:  # fmt: skip
    """exp(-density x optical depth) along each ray (directions (H, W, 3)) through the world box
    [lo, hi] that holds every non-zero value of `sample` (world points (N, 3) -> (N,)), by
    `steps` midpoint samples per chord in fp64."""
    t_enter, t_exit = chord(eye, directions, lo, hi)
    span = np.maximum(t_exit - t_enter, 0.0).reshape(-1)
    start = t_enter.reshape(-1)
    d = directions.reshape(-1, 3)
    depth = np.zeros(len(span))
    dt = span / steps
    for k in range(steps):
        t = start + (k + 0.5) * dt
        depth += sample(eye + t[:, None] * d) * dt
    return np.exp(-density * depth).reshape(directions.shape[:2])
