"""Flipbook atlases of a sweep over `volume.time`: the frames in rows from the top left, as an
EXR, a PNG and a JSON index of the cells, one atlas per group of the other swept values."""

from __future__ import annotations

import contextlib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..files import atomic_path, read_rgba, write_rgba, write_text
from ..metrics import linear_to_srgb
from ..optional import missing
from .summary import PointResult, SweepSummary, format_value

__all__ = ["Atlas", "atlas", "straight_srgb8", "write_flipbook"]

F32 = npt.NDArray[np.float32]


def straight_srgb8(premultiplied: F32) -> npt.NDArray[np.uint8]:
    """Linear premultiplied RGBA as 8-bit sRGB with straight alpha, as the runner's previews:
    rgb divided by alpha where alpha > 0, sRGB-encoded (clamped to [0, 1]); alpha linear."""
    rgba = np.nan_to_num(np.asarray(premultiplied, dtype=np.float64), nan=0.0, posinf=0.0)
    alpha = rgba[..., 3:4]
    safe = np.where(alpha > 0, alpha, 1.0)
    rgb = np.where(alpha > 0, rgba[..., :3] / safe, rgba[..., :3])
    out = np.concatenate([linear_to_srgb(rgb), np.clip(alpha, 0.0, 1.0)], axis=-1)
    return (out * 255 + 0.5).astype(np.uint8)


@dataclass(frozen=True)
class Atlas:
    """Frames of one size in rows from the top left, ceil(sqrt(n)) columns, unused cells
    transparent zero: the layout a game's flipbook shader reads."""

    pixels: F32
    columns: int
    rows: int
    frame_width: int
    frame_height: int

    def cell(self, number: int) -> dict[str, Any]:
        """Where frame `number` is: x, y, its size, and uv = [u0, v0, u1, v1] from the top left."""
        row, column = divmod(number, self.columns)
        x, y = column * self.frame_width, row * self.frame_height
        width, height = self.columns * self.frame_width, self.rows * self.frame_height
        return {"x": x, "y": y, "width": self.frame_width, "height": self.frame_height,
                "uv": [x / width, y / height, (x + self.frame_width) / width,
                       (y + self.frame_height) / height]}  # fmt: skip


def atlas(images: list[F32], names: list[str]) -> Atlas:
    """The frames `images` (premultiplied float RGBA, copied exactly) as one atlas; ValueError
    naming the first frame whose size differs."""
    frame_h, frame_w = images[0].shape[:2]
    for name, image in zip(names, images, strict=True):
        if image.shape[:2] != (frame_h, frame_w):
            raise ValueError(
                f"flipbook frames differ in size: {names[0]} is {frame_w}x{frame_h}, {name} is "
                f"{image.shape[1]}x{image.shape[0]}"
            )
    columns = math.ceil(math.sqrt(len(images)))
    rows = math.ceil(len(images) / columns)
    pixels = np.zeros((rows * frame_h, columns * frame_w, 4), dtype=np.float32)
    for number, image in enumerate(images):
        row, column = divmod(number, columns)
        pixels[row * frame_h : (row + 1) * frame_h, column * frame_w : (column + 1) * frame_w] = (
            image
        )
    return Atlas(pixels, columns, rows, frame_w, frame_h)


_FLIPBOOK_NAME = re.compile(r"flipbook(-g\d+)?\.(exr|png|json)")


def _sort_time(value: Any) -> tuple[int, Any]:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (0, float(value))
    return (1, format_value(value))


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return format_value(value)  # JSON has no inf or nan
    if isinstance(value, list | tuple):
        return [_json_value(v) for v in value]
    return value


def write_flipbook(
    out_dir: Path, summary: SweepSummary, time_key: str = "volume.time"
) -> list[Path]:
    """Flipbook atlases when `time_key` is swept (else none): the points grouped by the values of
    the other swept keys (in a zipped sweep those change with time, frame by frame, so all the
    points make one flipbook), each group's frames in increasing time laid out row-major from the
    top-left, ceil(sqrt(n)) columns, unused cells transparent zero. Per group: an EXR (the
    frames' premultiplied float pixels, copied exactly), a PNG (8-bit sRGB, straight alpha) and
    a JSON index of the cells; named flipbook.* for one group, flipbook-g0.*, -g1.*... for
    several. Flipbook files of an earlier report that this one does not write are removed.
    Returns the files written (EXR, PNG, JSON per group)."""
    out_dir = Path(out_dir)
    groups: dict[tuple[str, ...], list[PointResult]] = {}
    swept = [k for k in summary.params if k != time_key]
    others = [] if summary.zip else swept
    if time_key in summary.params:
        for p in summary.points:
            if time_key not in p.values:
                raise ValueError(f"point {p.name} has no value for the swept {time_key}")
            groups.setdefault(tuple(format_value(p.values.get(k)) for k in others), []).append(p)
    written: list[Path] = []
    for number, members in enumerate(groups.values()):
        stem = "flipbook" if len(groups) == 1 else f"flipbook-g{number}"
        written += _write_one_flipbook(out_dir, stem, members, time_key, others, swept)
    keep = {path.name for path in written}
    if out_dir.is_dir():
        for stale in out_dir.iterdir():
            if _FLIPBOOK_NAME.fullmatch(stale.name) and stale.name not in keep:
                with contextlib.suppress(FileNotFoundError):
                    stale.unlink()
    return written


def _write_one_flipbook(
    out_dir: Path,
    stem: str,
    members: list[PointResult],
    time_key: str,
    others: list[str],
    swept: list[str],
) -> list[Path]:
    frames = sorted(members, key=lambda p: (_sort_time(p.values[time_key]), p.index))
    sheet = atlas([read_rgba(out_dir / p.exr) for p in frames],
                  [f"{p.name} ({p.exr})" for p in frames])  # fmt: skip
    columns, rows = sheet.columns, sheet.rows
    frame_w, frame_h = sheet.frame_width, sheet.frame_height
    width, height = columns * frame_w, rows * frame_h
    cells = []
    for number, p in enumerate(frames):
        cells.append(
            {
                "index": number,
                "point": p.index,
                "time": _json_value(p.values[time_key]),
                # The keys that change from frame to frame with time (a zipped sweep's).
                **(
                    {"values": {k: _json_value(p.values.get(k)) for k in swept if k not in others}}
                    if len(swept) > len(others)
                    else {}
                ),
                "name": p.name,
                **sheet.cell(number),
            }
        )
    exr_path, png_path, json_path = (out_dir / f"{stem}.{ext}" for ext in ("exr", "png", "json"))
    write_rgba(exr_path, sheet.pixels)
    # The PNG preview is drawn with Pillow; where it is not installed (the bundle) the atlas is
    # the EXR alone, and the index says there is no PNG.
    drawn = not missing("PIL")
    if drawn:
        from PIL import Image

        with atomic_path(png_path) as temporary:
            Image.fromarray(straight_srgb8(sheet.pixels), "RGBA").save(temporary, format="PNG")
    else:
        png_path.unlink(missing_ok=True)  # an earlier report's, no longer this atlas
    index = {
        "version": 1,
        "rows": rows,
        "columns": columns,
        "frame_width": frame_w,
        "frame_height": frame_h,
        "width": width,
        "height": height,
        "time_key": time_key,
        "group": {k: _json_value(frames[0].values.get(k)) for k in others},
        "exr": exr_path.name,
        "png": png_path.name if drawn else None,
        "origin": "top-left",
        "uv_note": "uv = [u0, v0, u1, v1], normalised, v growing downwards from the top-left",
        "frames": cells,
    }
    write_text(json_path, json.dumps(index, indent=2) + "\n")
    return [exr_path, png_path, json_path] if drawn else [exr_path, json_path]
