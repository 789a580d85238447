"""Colour ramps: gradient stops, or a ramp image, baked into the 1D look-up tables the shaders
sample (the fireball's gradient, a texture's transfer function, the flame's profile colours)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy loads with the first ramp baked: a scene without one needs none
    import numpy as np
    import numpy.typing as npt

__all__ = ["LUT_SIZE", "RampImageError", "bake_gradient", "stops_from_image"]

LUT_SIZE = 256


def bake_gradient(
    stops: Sequence[Sequence[float]], size: int = LUT_SIZE
) -> npt.NDArray[np.float64]:
    """Bake `[pos, r, g, b, a]` stops (pos strictly increasing) into a (size, 4) linear RGBA ramp.

    Entry k is the piecewise-linear interpolation of the stops at u = (k + 0.5) / size, the texel
    centre the runner's linear filter reproduces (docs/job-format.md), clamped to the first and
    last stop outside their range.
    """
    import numpy as np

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


class RampImageError(ValueError):
    """A ramp image that cannot be read; the message says why."""


def _srgb_to_linear(encoded: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    import numpy as np

    return np.where(encoded <= 0.04045, encoded / 12.92, ((encoded + 0.055) / 1.055) ** 2.4)


def stops_from_image(path: Path) -> list[list[float]]:
    """The middle row of a ramp image as stops: pixel i of W at pos (i + 0.5) / W.

    EXR (linear float, through OpenEXR) and TIFF (through tifffile; float is linear, 8- and
    16-bit integers are sRGB-encoded and linearised; alpha is linear) are read; an image without
    alpha is opaque. Between and beyond the pixel centres the LUT interpolates and clamps like a
    linearly filtered texture of the row."""
    import numpy as np
    import OpenEXR

    suffix = path.suffix.lower()
    if suffix == ".exr":
        with OpenEXR.File(str(path)) as exr:
            channels = exr.channels()
            if "RGBA" in channels:
                pixels = np.asarray(channels["RGBA"].pixels, dtype=np.float64)
            elif "RGB" in channels:
                pixels = np.asarray(channels["RGB"].pixels, dtype=np.float64)
            else:
                raise RampImageError(f"{path}: has no RGB or RGBA channels")
    elif suffix in (".tif", ".tiff"):
        import tifffile  # only for TIFF ramps: it is a tenth of `vkvol render`'s imports

        raw = tifffile.imread(path)
        if raw.ndim != 3 or raw.shape[2] not in (3, 4):
            raise RampImageError(f"{path}: expected an RGB or RGBA image, got shape {raw.shape}")
        if np.issubdtype(raw.dtype, np.integer):
            scaled = raw.astype(np.float64) / np.iinfo(raw.dtype).max
            pixels = scaled.copy()
            pixels[..., :3] = _srgb_to_linear(scaled[..., :3])
        else:
            pixels = raw.astype(np.float64)
    else:
        raise RampImageError(f"{path}: a ramp image must be .exr or .tif/.tiff")
    row = pixels[pixels.shape[0] // 2]
    if row.shape[0] < 2:
        raise RampImageError(f"{path}: a ramp needs at least 2 pixels across")
    if row.shape[1] == 3:
        row = np.concatenate([row, np.ones((row.shape[0], 1))], axis=1)
    if not np.all(np.isfinite(row)):
        raise RampImageError(f"{path}: has pixels that are not finite numbers")
    width = row.shape[0]
    return [[(i + 0.5) / width, *map(float, row[i])] for i in range(width)]
