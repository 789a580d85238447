"""The GPU's linear texture filtering in fp64: texel centres at (i + 0.5) / n, clamp-to-edge or
repeat addressing, as the runner's samplers read the ramps, volumes, noise and profiles."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..lut import bake_gradient

Array = npt.NDArray[np.float64]


def read_lut(table: Array, u: Array) -> Array:
    """`texture(sampler1D, u)` of a baked (N, 4) ramp: linear between texel centres at
    (i + 0.5) / N, clamped to the end texels outside them."""
    position = np.clip(u * len(table) - 0.5, 0.0, len(table) - 1.0)
    base = np.minimum(np.floor(position).astype(np.int64), len(table) - 2)
    fraction = (position - base)[:, None]
    return table[base] + fraction * (table[base + 1] - table[base])


def ramp(stops: Sequence[Sequence[float]], u: Array) -> Array:
    """A gradient's stops, baked as the runner receives them, read at u."""
    return read_lut(_baked(tuple(tuple(float(v) for v in stop) for stop in stops)), u)


@functools.cache
def _baked(stops: tuple[tuple[float, ...], ...]) -> Array:
    """bake_gradient, once per gradient: a march reads the same ramp at every step."""
    table = bake_gradient(stops)
    table.flags.writeable = False
    return table


def sample_linear(texture: Array, coordinates: Array, repeat: bool) -> Array:
    """`texture(sampler3D, uvw)` of a scalar (D, H, W) volume or `texture(sampler2D, uv)` of a
    (H, W, C) picture at normalised coordinates (N, 3) or (N, 2), x first."""
    axes = coordinates.shape[1]
    if axes == 3 and texture.ndim == 3:
        return _trilinear(texture, coordinates, repeat)
    sizes = texture.shape[:axes][::-1]
    position = coordinates * np.array(sizes) - 0.5
    base = np.floor(position)
    fraction = position - base
    result = 0.0
    for corner in range(1 << axes):
        index, weight = [], np.ones(len(coordinates))
        for a in range(axes):
            bit = (corner >> a) & 1
            i = base[:, a].astype(np.int64) + bit
            i = np.mod(i, sizes[a]) if repeat else np.clip(i, 0, sizes[a] - 1)
            index.append(i)
            weight = weight * (fraction[:, a] if bit else 1 - fraction[:, a])
        value = texture[tuple(index[::-1])]  # arrays are stored slowest axis first
        result = result + (weight[:, None] * value if value.ndim == 2 else weight * value)
    return result


def _trilinear(texture: Array, coordinates: Array, repeat: bool) -> Array:
    """sample_linear of a scalar 3D texture, by flat gathers and nested lerps (the integrator
    of a large texture volume spends its time here)."""
    depth, height, width = texture.shape
    flat = texture.reshape(-1)
    position = coordinates * np.array([width, height, depth], dtype=np.float64) - 0.5
    base = np.floor(position)
    fx, fy, fz = (position - base).T
    corners = []
    for a, size in enumerate((width, height, depth)):
        i = base[:, a].astype(np.int64)
        if repeat:
            corners.append((np.mod(i, size), np.mod(i + 1, size)))
        else:
            corners.append((np.clip(i, 0, size - 1), np.clip(i + 1, 0, size - 1)))
    (x0, x1), (y0, y1), (z0, z1) = corners
    rows = [(z * height + y) * width for z in (z0, z1) for y in (y0, y1)]
    lerps = []
    for row in rows:  # along x, for (z0, y0), (z0, y1), (z1, y0), (z1, y1)
        v0 = np.take(flat, row + x0)
        lerps.append(v0 + fx * (np.take(flat, row + x1) - v0))
    c0 = lerps[0] + fy * (lerps[1] - lerps[0])
    c1 = lerps[2] + fy * (lerps[3] - lerps[2])
    return c0 + fz * (c1 - c0)
