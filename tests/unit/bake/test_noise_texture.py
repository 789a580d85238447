"""The flame's tileable noise texture (`vkvol.bake.noise`): the fp64 Improved Noise sampled at
voxel centres with a period of NOISE_CELLS lattice cells, so that opposite faces continue each
other."""

from __future__ import annotations

import numpy as np
import pytest
from vkvol.bake import (
    NOISE_CELLS,
    NOISE_SIZE,
    BakeError,
    noise_coordinates,
    noise_texture,
)
from vkvol.cpu.noise import improved_noise


def test_noise_texture_tiles() -> None:
    texture = noise_texture()
    assert texture.shape == (NOISE_SIZE,) * 3 and texture.dtype == np.float32
    assert (NOISE_SIZE, NOISE_CELLS) == (64, 8)
    assert texture.std() > 0.1 and np.abs(texture).max() <= 1.1
    c = noise_coordinates()
    np.testing.assert_array_equal(c, (np.arange(64) + 0.5) * 8 / 64)
    # The voxel after the last one, at x + P, is the first voxel again, exactly in fp64: the
    # texture's opposite faces continue each other, on each axis.
    past = c[-1] + (c[1] - c[0])
    assert past == c[0] + NOISE_CELLS
    first = texture.astype(np.float64)
    for axis in range(3):
        grid = list(np.meshgrid(c, c, c, indexing="ij"))  # z, y, x coordinates
        face0 = [np.take(g, [0], axis=axis) for g in grid]
        beyond = list(face0)
        beyond[axis] = np.full_like(face0[axis], past)
        at_face = improved_noise(face0[2], face0[1], face0[0], NOISE_CELLS)
        np.testing.assert_array_equal(
            improved_noise(beyond[2], beyond[1], beyond[0], NOISE_CELLS), at_face
        )
        np.testing.assert_array_equal(at_face.astype(np.float32), np.take(texture, [0], axis))
        # Across the seam the noise moves no more than between any two neighbours inside.
        seam = np.abs(np.take(first, [-1], axis) - np.take(first, [0], axis)).max()
        inside = np.abs(np.diff(first, axis=axis)).max()
        assert seam <= inside * (1 + 1e-6)


def test_noise_cells_is_a_parameter() -> None:
    assert not np.array_equal(noise_texture(cells=4), noise_texture(cells=8))
    small = noise_texture(size=16, cells=4)
    assert small.shape == (16, 16, 16)
    for cells in (0, 3, 12, 128):
        with pytest.raises(BakeError, match="divisor of 256"):
            noise_texture(cells=cells)
