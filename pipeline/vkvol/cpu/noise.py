"""Perlin's Improved Noise and turbulence in fp64, as shaders/include/noise.glsl computes them
(Perlin, "Improving Noise", SIGGRAPH 2002), with the permutation of perlin_permutation.h."""

from __future__ import annotations

import functools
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
    """Perlin's table as an array (the header's one copy), read once; a fresh copy each call."""
    return _permutation().copy()


@functools.cache
def _permutation() -> npt.NDArray[np.int64]:
    table = np.array(perlin_permutation(), dtype=np.int64)
    if PERIOD & (PERIOD - 1) or len(table) != PERIOD:
        raise NoiseError(f"the noise table must have a power-of-two {PERIOD} entries")
    table.flags.writeable = False
    return table


# Where Numba is absent the kernels run in the interpreter (about 30 us a noise evaluation):
# up to this many evaluations in a process (about 16 s), a flame's 64^3 noise texture among them;
# more (an fp64 reference of a noise scene) asks for Numba rather than run for hours.
INTERPRETED_MAX = 2**19
_interpreted = 0  # evaluations the interpreter has done in this process


def _kernels(evaluations: int) -> Any:
    """The point-by-point noise (noise_kernels.py), imported on first use, for a call of that
    many noise evaluations; without Numba, ModuleNotFoundError naming numba once the process's
    evaluations would pass INTERPRETED_MAX."""
    global _interpreted
    from . import noise_kernels

    if not noise_kernels.COMPILED:
        if _interpreted + evaluations > INTERPRETED_MAX:
            raise ModuleNotFoundError(
                f"{_interpreted + evaluations} noise evaluations need numba (without it, at "
                f"most {INTERPRETED_MAX} in a process)",
                name="numba",
            )
        _interpreted += evaluations
    return noise_kernels


def improved_noise(
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    z: npt.ArrayLike,
    period: int = PERIOD,
    table: npt.NDArray[np.int64] | None = None,
) -> Array:
    """`vkvol_noise` (Perlin's reference Improved Noise) in fp64, over arrays of any shape.

    With `period` P (a divisor of PERIOD, 256) the lattice wraps every P cells, so that
    noise(x + P, y, z) = noise(x, y, z); P = PERIOD is the reference noise itself.
    """
    if period < 1 or PERIOD % period:
        raise NoiseError(f"a noise period must divide {PERIOD}, got {period}")
    perm = _permutation() if table is None else np.ascontiguousarray(table, dtype=np.int64)
    if perm.shape != (PERIOD,):
        raise NoiseError(f"a noise table must have {PERIOD} entries, got shape {perm.shape}")
    xs, ys, zs = np.broadcast_arrays(*(np.asarray(c, dtype=np.float64) for c in (x, y, z)))
    out = np.empty(xs.shape)
    flat = [np.ascontiguousarray(c).reshape(-1) for c in (xs, ys, zs)]
    _kernels(out.size).noise_points(*flat, period, perm, out.reshape(-1))
    return out


def turbulence(p: Array, offset: npt.ArrayLike, octaves: int, wrap: bool = True) -> Array:
    """`vkvol_turbulence`: the sum over octaves of |noise(p * s + offset * s)| / s, s = 2^k, for
    points (N, 3). The shader wraps each octave's offset by the noise period (exact, the noise
    being periodic); `wrap=False` is the unwrapped truth that wrapping must agree with."""
    scales = 2.0 ** np.arange(octaves)
    shifts = np.broadcast_to(np.asarray(offset, dtype=np.float64), (3,)) * scales[:, None]
    if wrap:
        shifts = np.mod(shifts, float(PERIOD))
    points = np.ascontiguousarray(p, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"turbulence takes points of shape (N, 3), got {points.shape}")
    total = np.empty(len(points))
    kernels = _kernels(len(points) * len(shifts))
    kernels.turbulence_points(points, np.ascontiguousarray(shifts), _permutation(), total)
    return total
