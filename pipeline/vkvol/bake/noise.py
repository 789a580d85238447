"""The talk's "noise stored in a 3D texture": a tileable size^3 texture of Improved Noise."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..cpu.noise import PERIOD, improved_noise
from ..files import write_array
from ..interface import PERMUTATION_HEADER, perlin_permutation
from .store import Asset, BakeError, Baker

__all__ = [
    "NOISE_CELLS",
    "NOISE_SIZE",
    "check_noise_parameters",
    "noise_coordinates",
    "noise_texture",
]

NOISE_SIZE = 64
NOISE_CELLS = 8
FloatArray = npt.NDArray[np.float64]


def noise_coordinates(size: int = NOISE_SIZE, cells: int = NOISE_CELLS) -> FloatArray:
    """The lattice coordinates of the voxel centres along one axis: (i + 0.5) * cells / size."""
    return (np.arange(size, dtype=np.float64) + 0.5) * (cells / size)


def check_noise_parameters(size: int, cells: int) -> None:
    if size < 1:
        raise BakeError(f"the noise texture needs at least 1 voxel, got {size}")
    if cells < 1 or PERIOD % cells or cells > size:
        raise BakeError(
            f"noise cells must be a divisor of {PERIOD} (1, 2, 4, ... {PERIOD}) and at most the "
            f"texture size {size}, got {cells}"
        )


def noise_texture(
    size: int = NOISE_SIZE,
    cells: int = NOISE_CELLS,
    permutation: npt.NDArray[np.int64] | None = None,
) -> npt.NDArray[np.float32]:
    """A tileable size^3 texture of Improved Noise, shape (z, y, x): voxel (i, j, k) holds the
    noise of period `cells` at `noise_coordinates`, so voxel i + size would repeat voxel i."""
    check_noise_parameters(size, cells)
    c = noise_coordinates(size, cells)
    zz, yy, xx = np.meshgrid(c, c, c, indexing="ij")
    return improved_noise(xx, yy, zz, cells, permutation).astype(np.float32)


def bake_noise(baker: Baker, size: int, cells: int, root: Path | None) -> Asset:
    check_noise_parameters(size, cells)
    permutation = np.array(perlin_permutation(root), dtype=np.int64)
    inputs = {"size": size, "cells": cells, "permutation": permutation.tolist()}
    entry = {
        "dims": [size, size, size],
        "dtype": "f32",
        "channels": 1,
        "layout": f"x fastest; voxel (i, j, k) is noise((i + 0.5) * {cells} / {size}, ...) with "
        f"the lattice wrapped every {cells} cells, so the texture tiles",
        "from": {
            "function": "Perlin's Improved Noise (2002), fp64 reference",
            "permutation": str(PERMUTATION_HEADER),
            "cells": cells,
            "period_voxels": size,
        },
    }
    return baker.add(
        "noise",
        inputs,
        entry,
        lambda path: write_array(path, noise_texture(size, cells, permutation)),
        size**3 * 4,
    )
