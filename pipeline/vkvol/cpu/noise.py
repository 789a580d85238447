"""Perlin's Improved Noise and turbulence in fp64, as shaders/include/noise.glsl computes them
(Perlin, "Improving Noise", SIGGRAPH 2002), with the permutation of perlin_permutation.h."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from ..interface import interface, perlin_permutation

__all__ = ["PERIOD", "NoiseError", "improved_noise", "permutation", "turbulence"]

Array = npt.NDArray[np.float64]
# The lattice's period, the permutation table's length: noise(x + PERIOD) = noise(x).
PERIOD = int(interface().noise_period)


class NoiseError(ValueError):
    """A noise parameter that cannot be used (a period that does not divide 256)."""


def permutation() -> npt.NDArray[np.int64]:
    """Perlin's table as an array (the header's one copy)."""
    return np.array(perlin_permutation(), dtype=np.int64)


def _fade(t: Array) -> Array:  # vkvol_fade
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def _lerp(t: Array, a: Array, b: Array) -> Array:
    return a + t * (b - a)


def _grad(hash_: npt.NDArray[np.int64], x: Array, y: Array, z: Array) -> Array:  # vkvol_grad
    h = hash_ & 15
    u = np.where(h < 8, x, y)
    v = np.where(h < 4, y, np.where((h == 12) | (h == 14), x, z))
    return np.where(h & 1 == 0, u, -u) + np.where(h & 2 == 0, v, -v)


def improved_noise(
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    z: npt.ArrayLike,
    period: int = PERIOD,
    table: npt.NDArray[np.int64] | None = None,
) -> Array:
    """`vkvol_noise` (Perlin's reference Improved Noise) in fp64, vectorised over arrays.

    With `period` P (a divisor of PERIOD, 256) the lattice wraps every P cells, so that
    noise(x + P, y, z) = noise(x, y, z); P = PERIOD is the reference noise itself.
    """
    if period < 1 or PERIOD % period:
        raise NoiseError(f"a noise period must divide {PERIOD}, got {period}")
    perm = permutation() if table is None else table
    xs, ys, zs = np.broadcast_arrays(*(np.asarray(c, dtype=np.float64) for c in (x, y, z)))
    cells = [np.floor(c) for c in (xs, ys, zs)]
    x0, y0, z0 = (c.astype(np.int64) % period for c in cells)
    x1, y1, z1 = ((c + 1) % period for c in (x0, y0, z0))
    fx, fy, fz = (c - f for c, f in zip((xs, ys, zs), cells, strict=True))
    u, v, w = _fade(fx), _fade(fy), _fade(fz)

    def hashed(i: Any, j: Any, k: Any) -> npt.NDArray[np.int64]:
        # p[p[p[X] + Y] + Z] of the reference, its doubled table being indices mod PERIOD.
        return perm[(perm[(perm[i] + j) % PERIOD] + k) % PERIOD]

    return _lerp(
        w,
        _lerp(
            v,
            _lerp(
                u, _grad(hashed(x0, y0, z0), fx, fy, fz), _grad(hashed(x1, y0, z0), fx - 1, fy, fz)
            ),
            _lerp(
                u,
                _grad(hashed(x0, y1, z0), fx, fy - 1, fz),
                _grad(hashed(x1, y1, z0), fx - 1, fy - 1, fz),
            ),
        ),
        _lerp(
            v,
            _lerp(
                u,
                _grad(hashed(x0, y0, z1), fx, fy, fz - 1),
                _grad(hashed(x1, y0, z1), fx - 1, fy, fz - 1),
            ),
            _lerp(
                u,
                _grad(hashed(x0, y1, z1), fx, fy - 1, fz - 1),
                _grad(hashed(x1, y1, z1), fx - 1, fy - 1, fz - 1),
            ),
        ),
    )


def turbulence(p: Array, offset: npt.ArrayLike, octaves: int, wrap: bool = True) -> Array:
    """`vkvol_turbulence`: the sum over octaves of |noise(p * s + offset * s)| / s, s = 2^k, for
    points (N, 3). The shader wraps each octave's offset by the noise period (exact, the noise
    being periodic); `wrap=False` is the unwrapped truth that wrapping must agree with."""
    offset = np.asarray(offset, dtype=np.float64)
    total = np.zeros(len(p))
    scale = 1.0
    for _ in range(octaves):
        shift = np.mod(offset * scale, float(PERIOD)) if wrap else offset * scale
        q = p * scale + shift
        total += np.abs(improved_noise(q[:, 0], q[:, 1], q[:, 2])) / scale
        scale *= 2.0
    return total
