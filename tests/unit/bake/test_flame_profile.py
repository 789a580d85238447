"""The flame's baked profile (`vkvol.bake.profile`): a revolved teardrop, clear of every edge,
hot in its round part and cool at the tip, coloured by the gradient, round in world space."""

from __future__ import annotations

import numpy as np
import pytest
from vkvol.bake import (
    PROFILE_HEIGHT,
    PROFILE_WIDTH,
    BakeError,
    flame_profile,
)
from vkvol.scene import (
    DEFAULT_FLAME_GRADIENT,
)


def profile_geometry(rgba: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row (top first): the flame's width in texels and its largest alpha."""
    inside = rgba[..., 3] > 0
    return inside.sum(axis=1), rgba[..., 3].max(axis=1)


def test_the_profile_shape_and_type() -> None:
    rgba = flame_profile(DEFAULT_FLAME_GRADIENT)
    assert rgba.shape == (PROFILE_HEIGHT, PROFILE_WIDTH, 4) == (128, 64, 4)
    assert rgba.dtype == np.float32 and rgba.flags.c_contiguous
    assert np.all(np.isfinite(rgba)) and rgba.min() >= 0.0
    assert rgba[..., 3].max() <= 1.0
    assert flame_profile(DEFAULT_FLAME_GRADIENT, 16, 40).shape == (40, 16, 4)


def test_the_profile_is_a_teardrop_clear_of_every_edge() -> None:
    rgba = flame_profile(DEFAULT_FLAME_GRADIENT)
    height = rgba.shape[0]
    widths, _ = profile_geometry(rgba)
    rows = np.flatnonzero(widths)
    top, bottom = rows[0], rows[-1]
    # The look-up clamps at the edges: they must be clear (nothing beyond the box's side, above
    # the tip or below the base), and so is every texel outside the shape.
    assert np.all(rgba[:, -8:] == 0.0), "the right edge (the box's side) is clear"
    assert np.all(rgba[:4] == 0.0) and np.all(rgba[-4:] == 0.0)
    assert np.all(rgba[rgba[..., 3] == 0.0] == 0.0), "nothing but the flame has colour"
    # The tip near the top, the base above the bottom; widest in the bottom third.
    assert top < 0.12 * height, top
    assert bottom > 0.8 * height, bottom
    widest = int(np.argmax(widths))
    assert widest > height * 2 / 3, widest
    # It narrows monotonically from its widest row to the tip, to a point.
    assert np.all(np.diff(widths[top : widest + 1]) >= 0)
    assert widths[top] <= 2 and widths[widest] >= 0.4 * rgba.shape[1]
    # The flame is solid between its outline and the axis.
    for row in rows:
        assert np.all(rgba[row, : widths[row], 3] > 0), row


def test_the_profile_is_hot_in_the_round_part_and_cool_at_the_tip() -> None:
    rgba = flame_profile(DEFAULT_FLAME_GRADIENT)
    height = rgba.shape[0]
    luminance = rgba[..., :3] @ np.array([0.2126, 0.7152, 0.0722])
    hottest = np.unravel_index(np.argmax(luminance), luminance.shape)
    assert hottest[1] < 4, "on the axis"
    assert 0.55 * height < hottest[0] < 0.8 * height, "in the lower part"
    assert luminance.max() > 4.0, "HDR: the core is brighter than 1"
    widths, _ = profile_geometry(rgba)
    top = np.flatnonzero(widths)[0]
    assert luminance[top : top + 4].max() < 0.25 * luminance.max()
    # Along the axis, the colour warms from red at the tip to white in the core.
    axis = rgba[:, 0, :3]
    tip = axis[top + 2]
    assert tip[0] > 2 * tip[2], "a red-orange tip"
    core = axis[hottest[0]]
    assert core[2] > 0.4 * core[0], "a white-yellow core"


def test_the_profile_follows_the_gradient_and_the_box() -> None:
    default = flame_profile(DEFAULT_FLAME_GRADIENT)
    blue = [[0.0, 0.0, 0.0, 5.0, 1.0], [1.0, 0.0, 0.0, 1.0, 0.0]]
    mine = flame_profile(blue)
    assert np.array_equal(mine[..., 3] > 0, default[..., 3] > 0), "the same shape"
    assert np.all(mine[..., :2] == 0) and mine[..., 2].max() > 3.0
    # Round in world space: a wider box gets a profile that is narrower in texels.
    wide = flame_profile(DEFAULT_FLAME_GRADIENT, aspect=1.0)
    assert (wide[..., 3] > 0).sum(axis=1).max() <= (default[..., 3] > 0).sum(axis=1).max()
    with pytest.raises(BakeError):
        flame_profile(DEFAULT_FLAME_GRADIENT, 1, 128)
    with pytest.raises(BakeError):
        flame_profile(DEFAULT_FLAME_GRADIENT, aspect=0.0)
