"""What a static volume bakes: the talk's precomputed gradients (stored in RGB, for lighting)
and a coarse maximum-density grid (for skipping empty space)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..interface import interface

__all__ = ["MAX_GRID_APRON", "MAX_GRID_BLOCK", "gradients", "max_grid", "max_grid_dims"]

# Voxels per cell of the grid along each axis: the interface header's, which the shader maps
# cells by.
MAX_GRID_BLOCK = interface().skip_grid_block
MAX_GRID_APRON = 1  # trilinear filtering reads the neighbouring voxel on each side
FloatArray = npt.NDArray[np.float64]


def _difference(values: FloatArray, axis: int) -> FloatArray:
    """d(values)/d(index) along `axis`: central differences, one-sided on the two faces."""
    v = np.moveaxis(values, axis, 0)
    out = np.zeros_like(v)
    if v.shape[0] >= 2:
        out[1:-1] = (v[2:] - v[:-2]) * 0.5
        out[0] = v[1] - v[0]
        out[-1] = v[-1] - v[-2]
    return np.moveaxis(out, 0, axis)


def gradients(values: npt.ArrayLike, voxel_size: Sequence[float]) -> npt.NDArray[np.float32]:
    """The gradient of a (z, y, x) volume in world units, shape (z, y, x, 3), channels
    (d/dx, d/dy, d/dz): central differences in voxel units (one-sided at the faces), divided
    by the voxel size (sx, sy, sz) of each axis. Computed in fp64, stored as f32."""
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 3:
        raise ValueError(f"a volume is a 3D array, got shape {v.shape}")
    sx, sy, sz = (float(s) for s in voxel_size)
    channels = [_difference(v, 2) / sx, _difference(v, 1) / sy, _difference(v, 0) / sz]
    return np.stack(channels, axis=-1).astype(np.float32)


def max_grid_dims(dims: Sequence[int], block: int = MAX_GRID_BLOCK) -> list[int]:
    """[x, y, z] cells of the max grid: ceil(n / block) per axis."""
    return [-(-n // block) for n in dims]


def max_grid(
    values: npt.ArrayLike, block: int = MAX_GRID_BLOCK, apron: int = MAX_GRID_APRON
) -> npt.NDArray[np.float32]:
    """The maximum of a (z, y, x) volume over each block^3 block (partial blocks at the far
    edges), each block widened by `apron` voxels on every side (clamped to the volume), since a
    trilinear sample inside a block reads its neighbours: cell b along an axis covers the voxels
    [b * block - apron, (b + 1) * block - 1 + apron]. Shape (ceil(z/block), ...)."""
    v = np.asarray(values, dtype=np.float32)
    if v.ndim != 3:
        raise ValueError(f"a volume is a 3D array, got shape {v.shape}")
    if block < 1 or apron < 0:
        raise ValueError(f"block must be >= 1 and apron >= 0, got {block}, {apron}")
    # The apron first: a running maximum over 2 * apron + 1 voxels along each axis (separable).
    for axis in range(3):
        moved = np.moveaxis(v, axis, 0)
        widened = moved.copy()
        for shift in range(1, min(apron, moved.shape[0] - 1) + 1):
            np.maximum(widened[shift:], moved[:-shift], out=widened[shift:])
            np.maximum(widened[:-shift], moved[shift:], out=widened[:-shift])
        v = np.moveaxis(widened, 0, axis)
    # Then the blocks: pad to whole blocks with -inf and reduce.
    pad = [(0, -n % block) for n in v.shape]
    padded = np.pad(v, pad, constant_values=-np.inf)
    gz, gy, gx = (n // block for n in padded.shape)
    return padded.reshape(gz, block, gy, block, gx, block).max(axis=(1, 3, 5))
