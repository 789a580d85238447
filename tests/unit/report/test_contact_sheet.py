"""contact.png (`vkvol.report.contact`): every point's preview composited over the background in a
grid, labelled, the recommended one framed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image
from support.sweep_summary import H, W
from vkvol.report import (
    SweepSummary,
    write_contact_sheet,
)
from vkvol.report.contact import (
    CONTACT_BORDER,
    CONTACT_LABEL_HEIGHT,
    CONTACT_PAD,
    CONTACT_RECOMMENDED_RGB,
    contact_layout,
    contact_origin,
)


def test_contact_sheet(tmp_path: Path, grid: SweepSummary) -> None:
    thumb = 64
    path = write_contact_sheet(tmp_path, grid, thumb=thumb)
    columns, rows, width, height = contact_layout(6, W, H, thumb)
    assert (columns, rows) == (3, 2)
    thumb_h = thumb * H // W  # 48
    assert width == 3 * (thumb + 2 * CONTACT_PAD)
    assert height == 2 * (thumb_h + 2 * CONTACT_PAD + CONTACT_LABEL_HEIGHT)
    with Image.open(path) as image:
        assert image.size == (width, height) and image.mode in ("RGB", "RGBA")
        pixels = np.asarray(image.convert("RGB")).astype(int)
    border = np.array(CONTACT_RECOMMENDED_RGB)
    for position in range(6):
        x, y = contact_origin(position, 6, W, H, thumb)
        assert (x, y) == (
            (position % 3) * (thumb + 2 * CONTACT_PAD) + CONTACT_PAD,
            (position // 3) * (thumb_h + 2 * CONTACT_PAD + CONTACT_LABEL_HEIGHT) + CONTACT_PAD,
        )
        ring = [
            pixels[y - CONTACT_BORDER // 2, x + thumb // 2],
            pixels[y + thumb_h + CONTACT_BORDER // 2, x + thumb // 2],
            pixels[y + thumb_h // 2, x - CONTACT_BORDER // 2],
            pixels[y + thumb_h // 2, x + thumb + CONTACT_BORDER // 2],
        ]
        is_border = [bool(np.all(c == border)) for c in ring]
        assert is_border == [position == grid.recommended] * 4, position
        # The thumbnail is the point's preview over the background: compare an inner pixel
        # (in the opaque-ish part, away from the alpha-0 columns) with the PNG composited.
        with Image.open(tmp_path / grid.points[position].png) as preview:
            rgba = np.asarray(preview.convert("RGBA")).astype(float) / 255
        cy, cx = H // 2, W // 2
        background = np.array(pixels[3, 3]) / 255  # a padding pixel
        expected = rgba[cy, cx, :3] * rgba[cy, cx, 3] + background * (1 - rgba[cy, cx, 3])
        got = pixels[y + cy * thumb_h // H + 1, x + cx * thumb // W + 1] / 255
        assert np.allclose(got, expected, atol=6 / 255), (position, got, expected)
    # Labels: some light text in the label area under the first thumbnail.
    x, y = contact_origin(0, 6, W, H, thumb)
    label = pixels[y + thumb_h + CONTACT_PAD : y + thumb_h + CONTACT_PAD + CONTACT_LABEL_HEIGHT]
    assert label[:, x : x + thumb].max() > 150
