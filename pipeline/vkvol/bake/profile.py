"""The flame's default cross-section: a procedural teardrop baked into an RGBA float EXR (the
talk's flame "cross-section" texture, for a flame without a profile image)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ..files import write_rgba
from ..scene import Flame
from .store import Asset, BakeError, Baker

__all__ = ["PROFILE_HEIGHT", "PROFILE_WIDTH", "bake_profile", "flame_profile"]

PROFILE_WIDTH = 64
PROFILE_HEIGHT = 128
# Part of the profile's hash: change it with the shape `flame_profile` draws.
PROFILE_SHAPE = "teardrop-1"
FloatArray = npt.NDArray[np.float64]


def _sd_teardrop(
    x: FloatArray, y: FloatArray, radius: float, tip_radius: float, length: float
) -> FloatArray:
    """The signed distance to a 2D teardrop (an uneven capsule, Quilez): a disc of `radius` at
    the origin joined by tangent lines to a disc of `tip_radius` at (0, length)."""
    x = np.abs(x)
    b = (radius - tip_radius) / length
    a = math.sqrt(1.0 - b * b)
    k = -b * x + a * y
    return np.where(
        k < 0.0,
        np.hypot(x, y) - radius,
        np.where(k > a * length, np.hypot(x, y - length) - tip_radius, a * x + b * y - radius),
    )


def _ramp_at(stops: Sequence[Sequence[float]], u: FloatArray) -> FloatArray:
    """The piecewise-linear ramp of `[pos, r, g, b, a]` stops at u, clamped at the ends."""
    table = np.asarray(stops, dtype=np.float64)
    return np.stack([np.interp(u, table[:, 0], table[:, c]) for c in range(1, 5)], axis=-1)


def flame_profile(
    stops: Sequence[Sequence[float]],
    width: int = PROFILE_WIDTH,
    height: int = PROFILE_HEIGHT,
    aspect: float = 2.0,
) -> npt.NDArray[np.float32]:
    """A candle flame's cross-section, shape (height, width, 4), linear RGBA, top row first, as
    shaders/volumes/flame.glsl reads it: column i is the distance (i + 0.5) / width from the axis
    in units of the box's half width, row j the height 1 - (j + 0.5) / height as a fraction of
    the box's height (the top row is the top of the flame).

    The shape is a teardrop, round in world space for a box `aspect` times as tall as it is wide:
    widest in the bottom third, narrowing to a tip near the top, clear of every edge of the
    image (the look-up clamps there). Inside, the depth below its outline is the temperature,
    hottest in the round part; `stops` map 1 - temperature to colour and opacity, so that the
    ramp's start is the core and its end the flame's edge. Outside the shape, RGBA is 0.
    """
    if width < 2 or height < 2:
        raise BakeError(f"a profile needs at least 2x2 texels, got {width}x{height}")
    if not (math.isfinite(aspect) and aspect > 0.0):
        raise BakeError(f"the box's aspect must be a positive number, got {aspect}")
    # Texel centres in units of the box's half width: x from the axis, y up from the bottom.
    x = (np.arange(width, dtype=np.float64) + 0.5) / width
    h = 1.0 - (np.arange(height, dtype=np.float64) + 0.5) / height
    y = h * 2.0 * aspect
    yy, xx = np.meshgrid(y, x, indexing="ij")
    # The round part's centre a quarter of the way up, its bottom at least a tenth above the
    # floor; the tip at 92 % of the height.
    scale = 2.0 * aspect  # box heights to half widths
    centre, tip = 0.27 * scale, 0.92 * scale
    radius = min(0.6, (0.27 - 0.1) * scale)
    tip_radius = 0.02 * min(1.0, scale)
    distance = _sd_teardrop(xx, yy - centre, radius, tip_radius, tip - centre)
    temperature = np.clip(-distance / radius, 0.0, 1.0)
    rgba = _ramp_at(stops, 1.0 - temperature)
    # A candle flame's base is dim and thin, where the air comes in: fade colour and opacity in
    # towards the round part's centre, so that the turbulence frays the tip, not the base.
    t = np.clip((yy - (centre - radius)) / (1.4 * radius), 0.0, 1.0)
    rgba *= ((t * t * (3.0 - 2.0 * t)) ** 2)[..., None]
    rgba[distance >= 0.0] = 0.0
    return rgba.astype(np.float32)


def _profile_aspect(bounds: Sequence[Sequence[float]]) -> float:
    """The box's height over its width (x), rounded so that the asset's hash is stable."""
    (x0, y0, _), (x1, y1, _) = bounds
    return round((y1 - y0) / (x1 - x0), 9)


def bake_profile(baker: Baker, volume: Flame) -> Asset:
    stops = volume.ramp
    aspect = _profile_aspect(volume.bounds)
    width, height = PROFILE_WIDTH, PROFILE_HEIGHT
    inputs = {
        "stops": stops,
        "width": width,
        "height": height,
        "aspect": aspect,
        "shape": PROFILE_SHAPE,
    }
    entry = {
        "dims": [width, height],
        "dtype": "f32",
        "channels": 4,
        "layout": "an RGBA float EXR, top row first: x is the distance from the flame's axis "
        "(left edge on the axis, right edge the box's side), the top row the top of the flame; "
        "linear colour, alpha the opacity",
        "from": {
            "key": "volume.gradient" if volume.gradient is not None else "default flame gradient",
            "stops": stops,
            "shape": "teardrop (uneven capsule) distance field, round for the box's aspect",
            "aspect": aspect,
        },
    }
    return baker.add(
        "profile",
        inputs,
        entry,
        lambda path: write_rgba(path, flame_profile(stops, width, height, aspect)),
        None,
        ext="exr",
    )
