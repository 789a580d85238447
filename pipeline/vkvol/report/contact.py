"""`contact.png`: every point's preview in a labelled grid, built with OpenImageIO."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from ..files import atomic_path
from .summary import PointResult, SweepSummary, format_value, metric_label, point_error, short_keys

__all__ = [
    "CONTACT_BORDER",
    "CONTACT_LABEL_HEIGHT",
    "CONTACT_PAD",
    "CONTACT_RECOMMENDED_RGB",
    "ContactLayout",
    "contact_layout",
    "contact_origin",
    "write_contact_sheet",
]

F32 = npt.NDArray[np.float32]


CONTACT_PAD = 8  # pixels around each thumbnail, inside its cell
CONTACT_BORDER = 4  # width of the recommended thumbnail's border (inside the padding)
CONTACT_FONT_SIZE = 12
CONTACT_LINE = 15  # pixels per label line
CONTACT_LABEL_LINES = 3  # up to two lines of swept values, then time and error
CONTACT_LABEL_HEIGHT = CONTACT_LINE * CONTACT_LABEL_LINES
CONTACT_MAX_COLUMNS = 8
CONTACT_BACKGROUND = (0.12, 0.12, 0.13)
CONTACT_TEXT = (0.88, 0.88, 0.88)
CONTACT_RECOMMENDED_RGB = (255, 153, 0)  # the recommended thumbnail's border, 8-bit
_FONT = "DroidSans"


class ContactLayout(NamedTuple):
    columns: int
    rows: int
    width: int  # of the sheet, pixels
    height: int


def _thumb_height(frame_w: int, frame_h: int, thumb: int) -> int:
    return max(1, round(thumb * frame_h / frame_w))


def contact_layout(n: int, frame_w: int, frame_h: int, thumb: int) -> ContactLayout:
    """The contact sheet of `n` frames of frame_w x frame_h shown `thumb` pixels wide: columns
    ceil(sqrt(n)) (at most 8), rows to hold them, each cell thumb + 2 pads wide and the
    thumbnail's height + 2 pads + the label tall. An empty sweep gets one empty cell."""
    columns = min(CONTACT_MAX_COLUMNS, max(1, math.ceil(math.sqrt(n))))
    rows = max(1, math.ceil(n / columns))
    cell_w = thumb + 2 * CONTACT_PAD
    cell_h = _thumb_height(frame_w, frame_h, thumb) + 2 * CONTACT_PAD + CONTACT_LABEL_HEIGHT
    return ContactLayout(columns, rows, columns * cell_w, rows * cell_h)


def contact_origin(
    position: int, n: int, frame_w: int, frame_h: int, thumb: int
) -> tuple[int, int]:
    """The top-left pixel of the `position`-th thumbnail on that sheet (row-major)."""
    columns = contact_layout(n, frame_w, frame_h, thumb).columns
    cell_w = thumb + 2 * CONTACT_PAD
    cell_h = _thumb_height(frame_w, frame_h, thumb) + 2 * CONTACT_PAD + CONTACT_LABEL_HEIGHT
    row, column = divmod(position, columns)
    return column * cell_w + CONTACT_PAD, row * cell_h + CONTACT_PAD


def _label_lines(summary: SweepSummary, p: PointResult, width: int) -> list[str]:
    """Up to two lines of `key=value` (greedy by rendered width), then time and error."""
    import OpenImageIO as oiio

    short = short_keys(list(p.values))
    words = [f"{short[k]}={format_value(v)}" for k, v in p.values.items()]
    lines: list[str] = []
    for word in words:
        trial = f"{lines[-1]} {word}" if lines else word
        fits = oiio.ImageBufAlgo.text_size(trial, CONTACT_FONT_SIZE, _FONT).width <= width
        if lines and fits:
            lines[-1] = trial
        else:
            lines.append(word)
    if len(lines) > CONTACT_LABEL_LINES - 1:
        lines = [*lines[: CONTACT_LABEL_LINES - 2], " ".join(lines[CONTACT_LABEL_LINES - 2 :])]
    metric = summary.budget_metric
    ms = f"{p.gpu_ms:.0f}" if abs(p.gpu_ms) >= 100 else f"{p.gpu_ms:.3g}"
    lines.append(
        f"{ms} ms  {metric_label(metric)} {point_error(p, metric):.3g}"
        + ("  (resumed)" if p.resumed else "")
    )
    return lines


def _render_label(lines: Sequence[str], width: int, colour: tuple[float, ...]) -> Any:
    """A label box (width x CONTACT_LABEL_HEIGHT, RGB float) with the lines drawn, clipped to
    it. Without the bundled font it tries OpenImageIO's default; without that, no text."""
    import OpenImageIO as oiio

    box = oiio.ImageBuf(oiio.ImageSpec(width, CONTACT_LABEL_HEIGHT, 3, oiio.FLOAT))
    oiio.ImageBufAlgo.fill(box, CONTACT_BACKGROUND)
    for number, line in enumerate(lines):
        baseline = number * CONTACT_LINE + CONTACT_FONT_SIZE
        for font in (_FONT, ""):
            if oiio.ImageBufAlgo.render_text(
                box, 1, baseline, line, CONTACT_FONT_SIZE, font, colour
            ):
                break
        box.geterror()  # clears a failed font's message
    return box


def _read_preview(path: Path) -> F32 | None:
    """A preview PNG as (H, W, 4) float RGBA in [0, 1], its (sRGB-encoded) colour premultiplied
    by its alpha for compositing; None when it cannot be read. Read with Pillow rather than
    OpenImageIO's cached reader, so that a rewritten preview is never shown stale."""
    from PIL import Image  # imported with the sheet: a bundle without Pillow leaves it out

    try:
        with Image.open(path) as image:
            rgba = np.asarray(image.convert("RGBA"), dtype=np.float32) / 255
    except OSError:
        return None
    if rgba.shape[0] == 0 or rgba.shape[1] == 0:
        return None
    rgba[..., :3] *= rgba[..., 3:4]
    return np.ascontiguousarray(rgba)


def _thumbnail(preview: F32, thumb: int) -> Any:
    """A preview resized to `thumb` wide (aspect kept) over the sheet's background, RGB float."""
    import OpenImageIO as oiio

    height = _thumb_height(preview.shape[1], preview.shape[0], thumb)
    source = oiio.ImageBuf(preview)
    resized = oiio.ImageBufAlgo.resize(source, roi=oiio.ROI(0, thumb, 0, height, 0, 1, 0, 4))
    background = oiio.ImageBuf(oiio.ImageSpec(thumb, height, 4, oiio.FLOAT))
    oiio.ImageBufAlgo.fill(background, (*CONTACT_BACKGROUND, 1.0))
    composite = oiio.ImageBufAlgo.over(resized, background)
    if composite.has_error:
        raise RuntimeError(f"cannot make a thumbnail: {composite.geterror()}")
    return oiio.ImageBufAlgo.channels(composite, (0, 1, 2))


def write_contact_sheet(out_dir: Path, summary: SweepSummary, thumb: int = 192) -> Path:
    """out_dir/contact.png, built with OpenImageIO: every point's PNG `thumb` wide in a grid on
    a dark background (cells as `contact_layout`, sized by the tallest frame), each labelled
    with its swept values and its time and error; the recommended one has an orange border. A
    preview that cannot be read is a dark red box labelled as missing."""
    import OpenImageIO as oiio

    if thumb < 1:
        raise ValueError(f"thumb must be at least 1 pixel, got {thumb}")
    out_dir = Path(out_dir)
    points = summary.points
    previews = [_read_preview(out_dir / p.png) for p in points]
    sizes = [(image.shape[1], image.shape[0]) for image in previews if image is not None]
    frame_w, frame_h = max(sizes, key=lambda s: s[1] / s[0]) if sizes else (4, 3)
    n = len(points)
    layout = contact_layout(n, frame_w, frame_h, thumb)
    cell_h = _thumb_height(frame_w, frame_h, thumb)
    sheet = oiio.ImageBuf(oiio.ImageSpec(layout.width, layout.height, 3, oiio.FLOAT))
    oiio.ImageBufAlgo.fill(sheet, CONTACT_BACKGROUND)
    recommended = tuple(c / 255 for c in CONTACT_RECOMMENDED_RGB)
    for position, p in enumerate(points):
        x, y = contact_origin(position, n, frame_w, frame_h, thumb)
        preview = previews[position]
        image = _thumbnail(preview, thumb) if preview is not None else None
        height = image.spec().height if image is not None else cell_h
        if position == summary.recommended:
            b = CONTACT_BORDER
            roi = oiio.ROI(x - b, x + thumb + b, y - b, y + height + b, 0, 1, 0, 3)
            oiio.ImageBufAlgo.fill(sheet, recommended, roi=roi)
        if image is None:
            missing = oiio.ROI(x, x + thumb, y, y + height, 0, 1, 0, 3)
            oiio.ImageBufAlgo.fill(sheet, (0.35, 0.05, 0.05), roi=missing)
            oiio.ImageBufAlgo.render_text(
                sheet, x + 4, y + 16, f"missing {p.png}", CONTACT_FONT_SIZE, _FONT, CONTACT_TEXT
            )
            sheet.geterror()
        else:
            oiio.ImageBufAlgo.paste(sheet, x, y, 0, 0, image)
        lines = _label_lines(summary, p, thumb)
        colour = recommended if position == summary.recommended else CONTACT_TEXT
        label = _render_label(lines, thumb, colour)
        oiio.ImageBufAlgo.paste(sheet, x, y + cell_h + CONTACT_PAD, 0, 0, label)
    if n == 0:
        oiio.ImageBufAlgo.render_text(
            sheet,
            CONTACT_PAD,
            CONTACT_PAD + 16,
            "no points",
            CONTACT_FONT_SIZE,
            _FONT,
            CONTACT_TEXT,
        )
        sheet.geterror()
    path = out_dir / "contact.png"
    with atomic_path(path) as temporary:
        if not sheet.write(str(temporary), oiio.UINT8, "png"):
            raise OSError(f"cannot write {path}: {sheet.geterror()}")
    return path
