"""The baked grids of a texture volume: its gradients in world units (central inside, one-sided
on the faces, x fastest, 3 floats a voxel) and its max-density grid (blocks with an apron)
against a brute-force max."""

from __future__ import annotations

import numpy as np
import pytest
from vkvol.bake import (
    gradients,
    max_grid,
)


def test_gradients_of_a_linear_ramp_are_exact() -> None:
    dims = (7, 6, 5)  # x, y, z
    k, j, i = np.meshgrid(*(np.arange(n) for n in dims[::-1]), indexing="ij")
    values = (2.0 * i + 3.0 * j - 1.0 * k + 100.0).astype(np.float32)  # shape (z, y, x)
    voxel = (0.25, 0.5, 2.0)
    g = gradients(values, voxel)
    assert g.shape == (5, 6, 7, 3) and g.dtype == np.float32
    expected = np.array([2.0 / 0.25, 3.0 / 0.5, -1.0 / 2.0], dtype=np.float32)
    np.testing.assert_array_equal(g[1:-1, 1:-1, 1:-1], np.broadcast_to(expected, (3, 4, 5, 3)))
    np.testing.assert_array_equal(g, np.broadcast_to(expected, g.shape))  # one-sided: exact too
    # x fastest, 3 floats per voxel: voxel (x=1, y=0, z=0) is bytes 12..24.
    assert np.frombuffer(g.tobytes()[12:24], dtype="<f4").tolist() == expected.tolist()


def test_gradients_are_central_inside_and_one_sided_on_the_faces() -> None:
    x = np.arange(6, dtype=np.float64)
    values = np.broadcast_to(x**2, (2, 3, 6)).astype(np.float32)
    g = gradients(values, (1.0, 1.0, 1.0))
    np.testing.assert_array_equal(g[0, 0, :, 0], [1.0, 2.0, 4.0, 6.0, 8.0, 9.0])
    np.testing.assert_array_equal(g[..., 1:], 0.0)
    flat = gradients(np.ones((1, 1, 4), np.float32), (1.0, 1.0, 1.0))
    np.testing.assert_array_equal(flat, 0.0)  # a single-voxel axis has no gradient


def brute_force_max_grid(values: np.ndarray, block: int, apron: int) -> np.ndarray:
    shape = [-(-n // block) for n in values.shape]
    out = np.empty(shape, dtype=np.float32)
    for index in np.ndindex(*shape):
        window = tuple(
            slice(max(0, b * block - apron), min(n, (b + 1) * block + apron))
            for b, n in zip(index, values.shape, strict=True)
        )
        out[index] = values[window].max()
    return out


def test_max_grid_of_a_spike() -> None:
    values = np.zeros((16, 16, 20), np.float32)  # z, y, x: 2 x 2 x 3 blocks, the last partial
    values[4, 8, 7] = 5.0  # z block 0 only; y voxel 8 is in block 1 and block 0's apron;
    grid = max_grid(values)  # x voxel 7 is in block 0 and block 1's apron
    assert grid.shape == (2, 2, 3) and grid.dtype == np.float32
    expected = np.zeros((2, 2, 3), np.float32)
    expected[0, 0:2, 0:2] = 5.0
    np.testing.assert_array_equal(grid, expected)
    values[:] = 0
    values[15, 15, 19] = 1.0  # the far corner, in the partial block
    expected[:] = 0
    expected[1, 1, 2] = 1.0
    np.testing.assert_array_equal(max_grid(values), expected)
    assert max_grid(values, apron=0).shape == (2, 2, 3)


@pytest.mark.parametrize(("block", "apron"), [(8, 1), (8, 0), (4, 2), (5, 1)])
def test_max_grid_matches_brute_force(block: int, apron: int) -> None:
    values = np.random.default_rng(block + apron).random((9, 13, 19), dtype=np.float32)
    np.testing.assert_array_equal(
        max_grid(values, block, apron), brute_force_max_grid(values, block, apron)
    )
