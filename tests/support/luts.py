"""The colour ramp's LUT as the contract defines it (docs/job-format.md, `luts`), computed here
without vkvol.lut: entry k is the ramp at u = (k + 0.5) / N, linear between the stops and clamped
to the first and last stop outside them."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt


def lut_of(stops: Sequence[Sequence[float]], size: int = 256) -> npt.NDArray[np.float64]:
    """(size, 4) RGBA entries of the ramp of `[position, r, g, b, a]` stops."""
    table = np.asarray(stops, dtype=np.float64)
    u = (np.arange(size) + 0.5) / size
    return np.stack([np.interp(u, table[:, 0], table[:, c]) for c in range(1, 5)], axis=-1)
