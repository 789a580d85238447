"""Perlin's Improved Noise and turbulence in fp64, compiled with Numba: the arithmetic of
shaders/include/noise.glsl (Perlin, "Improving Noise", SIGGRAPH 2002), one point at a time.

`noise.py` is the interface (arrays in, arrays out); this module is imported on first use, so
that only the commands that evaluate noise pay for Numba. Compiled code is cached on disk
(`cache=True`, next to this file or in Numba's user cache). No fastmath: every operation is the
IEEE fp64 one the array code performed, in the same order, so the values are the same bits.

Where Numba is not installed (the bundle, docs/bundle.md) the same functions run in the
interpreter: the same operations in the same order, so the same bits, at about 30 us a point
(`COMPILED` is False, and `noise.py` bounds how many points it asks of them).

The lattice period and the table length are powers of two (the period divides the table's 256
entries), so each index reduction `i mod n` is `i & (n - 1)`, also for negative cells.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

try:
    import numba
except ModuleNotFoundError:
    numba = None

__all__ = ["COMPILED", "noise_points", "turbulence_points"]

COMPILED = numba is not None


def _compiled(**options: Any) -> Callable[[Any], Any]:
    """numba.njit(cache=True, **options), or where Numba is absent the function as it is."""
    if numba is None:
        return lambda function: function
    return numba.njit(cache=True, **options)


@_compiled(inline="always")
def _fade(t: float) -> float:  # vkvol_fade
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


@_compiled(inline="always")
def _lerp(t: float, a: float, b: float) -> float:
    return a + t * (b - a)


@_compiled(inline="always")
def _grad(hash_: int, x: float, y: float, z: float) -> float:  # vkvol_grad
    h = hash_ & 15
    u = x if h < 8 else y
    v = y if h < 4 else (x if h == 12 or h == 14 else z)
    return (u if h & 1 == 0 else -u) + (v if h & 2 == 0 else -v)


@_compiled()
def _noise(x: float, y: float, z: float, period: int, perm: np.ndarray) -> float:  # vkvol_noise
    cell_x, cell_y, cell_z = np.floor(x), np.floor(y), np.floor(z)
    cells, size = period - 1, perm.shape[0] - 1
    x0, y0, z0 = np.int64(cell_x) & cells, np.int64(cell_y) & cells, np.int64(cell_z) & cells
    x1, y1, z1 = (x0 + 1) & cells, (y0 + 1) & cells, (z0 + 1) & cells
    fx, fy, fz = x - cell_x, y - cell_y, z - cell_z
    u, v, w = _fade(fx), _fade(fy), _fade(fz)
    # p[p[p[X] + Y] + Z] of the reference, its doubled table being indices mod the table size.
    a0, a1 = (perm[x0] + y0) & size, (perm[x1] + y0) & size
    b0, b1 = (perm[x0] + y1) & size, (perm[x1] + y1) & size
    return _lerp(
        w,
        _lerp(
            v,
            _lerp(
                u,
                _grad(perm[(perm[a0] + z0) & size], fx, fy, fz),
                _grad(perm[(perm[a1] + z0) & size], fx - 1, fy, fz),
            ),
            _lerp(
                u,
                _grad(perm[(perm[b0] + z0) & size], fx, fy - 1, fz),
                _grad(perm[(perm[b1] + z0) & size], fx - 1, fy - 1, fz),
            ),
        ),
        _lerp(
            v,
            _lerp(
                u,
                _grad(perm[(perm[a0] + z1) & size], fx, fy, fz - 1),
                _grad(perm[(perm[a1] + z1) & size], fx - 1, fy, fz - 1),
            ),
            _lerp(
                u,
                _grad(perm[(perm[b0] + z1) & size], fx, fy - 1, fz - 1),
                _grad(perm[(perm[b1] + z1) & size], fx - 1, fy - 1, fz - 1),
            ),
        ),
    )


@_compiled()
def noise_points(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, period: int, perm: np.ndarray, out: np.ndarray
) -> None:
    """out[i] = noise(x[i], y[i], z[i]) of lattice period `period`, for 1-D arrays."""
    for i in range(out.shape[0]):
        out[i] = _noise(x[i], y[i], z[i], period, perm)


@_compiled()
def turbulence_points(p: np.ndarray, shifts: np.ndarray, perm: np.ndarray, out: np.ndarray) -> None:
    """out[i] = sum over octaves k of |noise(p[i] * 2^k + shifts[k])| / 2^k, for points (N, 3)
    and one offset (3,) per octave in `shifts` (K, 3)."""
    period = perm.shape[0]
    for i in range(out.shape[0]):
        total = 0.0
        scale = 1.0
        for k in range(shifts.shape[0]):
            q_x = p[i, 0] * scale + shifts[k, 0]
            q_y = p[i, 1] * scale + shifts[k, 1]
            q_z = p[i, 2] * scale + shifts[k, 2]
            total += abs(_noise(q_x, q_y, q_z, period, perm)) / scale
            scale *= 2.0
        out[i] = total
