"""Colour ramps: gradient stops baked into the 1D look-up table the fireball shader samples."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

__all__ = ["LUT_SIZE", "bake_gradient"]

LUT_SIZE = 256


def bake_gradient(
    stops: Sequence[Sequence[float]], size: int = LUT_SIZE
) -> npt.NDArray[np.float64]:
    """Bake `[pos, r, g, b, a]` stops (pos strictly increasing) into a (size, 4) linear RGBA ramp.

    Entry k is the piecewise-linear interpolation of the stops at u = (k + 0.5) / size, the texel
    centre the runner's linear filter reproduces (docs/job-format.md), clamped to the first and
    last stop outside their range.
    """
    table = np.asarray(stops, dtype=np.float64)
    if table.ndim != 2 or table.shape[1] != 5 or table.shape[0] < 1:
        raise ValueError(f"gradient stops must be [pos, r, g, b, a] rows, got shape {table.shape}")
    if size < 2:
        raise ValueError(f"a LUT needs at least 2 entries, got {size}")
    positions = table[:, 0]
    if np.any(np.diff(positions) <= 0.0):
        raise ValueError("gradient stop positions must increase strictly")
    u = (np.arange(size, dtype=np.float64) + 0.5) / size
    # np.interp holds the end values outside [positions[0], positions[-1]]: the clamp we want.
    return np.stack([np.interp(u, positions, table[:, c]) for c in range(1, 5)], axis=1)
