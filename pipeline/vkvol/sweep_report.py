"""The report of a parameter sweep (issue #5): results.csv, a Pareto plot of GPU time against
error, a contact sheet of the previews, flipbook atlases of swept time, and report.md and
report.html that gather them. Pure Python over the files a sweep wrote: the points' EXRs and
PNGs, named relative to the sweep's output folder. Every file is written atomically."""

from __future__ import annotations

import contextlib
import csv
import html
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple
from urllib.parse import quote

import numpy as np
import numpy.typing as npt
from PIL import Image

from .files import atomic_path as _atomic
from .files import read_rgba as _read_exr
from .files import write_rgba as _write_exr
from .files import write_text as _write_text
from .metrics import linear_to_srgb

__all__ = [
    "CONTACT_BORDER",
    "CONTACT_LABEL_HEIGHT",
    "CONTACT_PAD",
    "CONTACT_RECOMMENDED_RGB",
    "ContactLayout",
    "PointResult",
    "SweepSummary",
    "contact_layout",
    "contact_origin",
    "error_floor",
    "format_value",
    "recommendation_text",
    "results_columns",
    "straight_srgb8",
    "write_contact_sheet",
    "write_flipbook",
    "write_html",
    "write_markdown",
    "write_pareto_png",
    "write_report",
    "write_results_csv",
]

F32 = npt.NDArray[np.float32]


@dataclass
class PointResult:
    index: int  # position of the point in the sweep (0..n-1)
    name: str  # image stem, e.g. "p0003"
    values: dict[str, Any]  # swept key -> this point's value (str, int, float, bool or list)
    series: str  # plot series: technique + feature set, e.g. "compute", "compute+jitter"
    technique: str
    gpu_ms: float  # median GPU ms of the repeats
    gpu_ms_runs: list[float]
    cpu_ms: float  # median CPU wall ms of one render
    samples: int
    samples_per_second: float
    rmse: float
    max_abs: float
    flip: float  # mean FLIP against the reference
    exr: str  # relative to the output folder: 32-bit float RGBA, linear, premultiplied alpha
    png: str  # relative path of its 8-bit sRGB preview PNG (straight alpha)
    shader_hash: str
    key: str  # the point's content hash
    resumed: bool  # rendered by an earlier, interrupted run and reused


@dataclass
class SweepSummary:
    scene: str  # the scene file as given
    device: str  # Vulkan device name, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
    driver: str
    params: list[str]  # swept keys, in order
    zip: bool
    repeat: int
    budget_metric: str  # "flip", "rmse" or "max_abs"
    budget: float
    reference: str  # one line: how the reference image was made
    reference_exr: str | None  # its path relative to the output folder
    points: list[PointResult]
    skipped: list[str]  # one line per grid point the scene schema refused as a conflict
    pareto: list[int]  # positions in `points` on the Pareto front, sorted by time
    recommended: int | None  # position in `points` of the cheapest point within the budget


METRIC_LABELS = {"flip": "FLIP", "rmse": "RMSE", "max_abs": "max abs"}


def _metric_label(metric: str) -> str:
    return METRIC_LABELS.get(metric, metric)


def _error(point: PointResult, metric: str) -> float:
    if metric not in METRIC_LABELS:
        raise ValueError(f"unknown budget metric {metric!r}: expected flip, rmse or max_abs")
    return float(getattr(point, metric))


# ---------------------------------------------------------------------------------------------
# Formatting


def format_value(value: Any) -> str:
    """`value` as TOML writes it: true/false, quoted and escaped strings, [a, b] arrays, inline
    tables, integers, and floats that keep their point (32.0), inf and nan."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a valid TOML basic string
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {format_value(v)}" for k, v in value.items()) + "}"
    return str(value)


def _csv_value(value: Any) -> str:
    """A swept value in results.csv: strings as they are, everything else as TOML."""
    return value if isinstance(value, str) else format_value(value)


def _ms(value: float) -> str:
    """Milliseconds to four significant digits, without an exponent above 1000."""
    if not math.isfinite(value):
        return str(value)
    return f"{value:.0f}" if abs(value) >= 1000 else f"{value:.4g}"


def _err(value: float) -> str:
    return f"{value:.4g}"


def _assignments(point: PointResult) -> str:
    return ", ".join(f"{k} = {format_value(v)}" for k, v in point.values.items())


def _short_keys(keys: Sequence[str]) -> dict[str, str]:
    """The last component of each dotted key, or the whole key where two share it."""
    last = [k.rsplit(".", 1)[-1] for k in keys]
    return {k: s if last.count(s) == 1 else k for k, s in zip(keys, last, strict=True)}


def recommendation_text(summary: SweepSummary) -> str:
    """One line: the cheapest point within the budget, its values, GPU time and error; or that
    none is within it, and the most accurate point with its error and time."""
    metric = summary.budget_metric
    label = _metric_label(metric)
    if summary.recommended is not None:
        p = summary.points[summary.recommended]
        where = f" ({_assignments(p)})" if p.values else ""
        return (
            f"recommended: {p.name}{where}: {_ms(p.gpu_ms)} ms GPU, "
            f"{label} {_err(_error(p, metric))} <= {summary.budget:g}"
        )
    if not summary.points:
        return f"recommended: none: the sweep has no points (budget {label} <= {summary.budget:g})"
    best = min(summary.points, key=lambda p: (_error(p, metric), p.gpu_ms))
    where = f" ({_assignments(best)})" if best.values else ""
    return (
        f"recommended: none within the budget {label} <= {summary.budget:g}; the most accurate "
        f"point is {best.name}{where}: {label} {_err(_error(best, metric))}, "
        f"{_ms(best.gpu_ms)} ms GPU"
    )


# ---------------------------------------------------------------------------------------------
# Atomic writes


def _relative(path: Path, out_dir: Path) -> str:
    """`path` relative to `out_dir`, with forward slashes, for links."""
    return Path(os.path.relpath(path, out_dir)).as_posix()


# ---------------------------------------------------------------------------------------------
# results.csv

FIXED_COLUMNS_BEFORE = ["index", "name"]
FIXED_COLUMNS_AFTER = [
    "series",
    "technique",
    "gpu_ms",
    "cpu_ms",
    "samples",
    "samples_per_second",
    "rmse",
    "max_abs",
    "flip",
    "pareto",
    "recommended",
    "resumed",
    "shader_hash",
    "exr",
    "png",
]


def results_columns(summary: SweepSummary) -> list[str]:
    """results.csv's header: index, name, the swept keys, then the measurements and flags."""
    return [*FIXED_COLUMNS_BEFORE, *summary.params, *FIXED_COLUMNS_AFTER]


def write_results_csv(out_dir: Path, summary: SweepSummary) -> Path:
    """out_dir/results.csv: one row per point. Swept values as TOML writes them (strings bare),
    numbers at full precision, the flags pareto, recommended and resumed as 0/1."""
    front = set(summary.pareto)
    path = Path(out_dir) / "results.csv"
    with _atomic(path) as temporary, open(temporary, "w", encoding="utf-8", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(results_columns(summary))
        for position, p in enumerate(summary.points):
            swept = [_csv_value(p.values[k]) if k in p.values else "" for k in summary.params]
            writer.writerow(
                [
                    p.index,
                    p.name,
                    *swept,
                    p.series,
                    p.technique,
                    repr(float(p.gpu_ms)),
                    repr(float(p.cpu_ms)),
                    p.samples,
                    repr(float(p.samples_per_second)),
                    repr(float(p.rmse)),
                    repr(float(p.max_abs)),
                    repr(float(p.flip)),
                    int(position in front),
                    int(position == summary.recommended),
                    int(p.resumed),
                    p.shader_hash,
                    p.exr,
                    p.png,
                ]
            )
    return path


# ---------------------------------------------------------------------------------------------
# pareto.png

PARETO_SIZE = (1200, 800)  # pixels
_MARKERS = ["o", "s", "^", "D", "v", "P", "X", "<", ">", "h"]


def _mpl_text(text: str) -> str:
    """Text for matplotlib with its mathtext `$` taken literally, and a leading `_` (which
    would hide a legend entry) kept."""
    text = text.replace("$", r"\$")
    return f" {text}" if text.startswith("_") else text


def error_floor(errors: Sequence[float]) -> float:
    """Where a log axis draws an error of exactly 0: a decade below the smallest positive error,
    or 1e-6 when none is positive."""
    positive = [e for e in errors if e > 0 and math.isfinite(e)]
    return min(positive) / 10 if positive else 1e-6


def write_pareto_png(out_dir: Path, summary: SweepSummary) -> Path:
    """out_dir/pareto.png (1200 x 800): log-log GPU ms against the budget metric, a marker
    series per `series`, the Pareto front as a step line, the recommended point ringed, the
    budget dashed; errors of 0 drawn at `error_floor`, which the legend names."""
    # Imported here: matplotlib is slow to import, and only this function needs it.
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter, LogFormatter

    metric = summary.budget_metric
    label = _metric_label(metric)
    width, height = PARETO_SIZE
    fig = Figure(figsize=(width / 100, height / 100), dpi=100, layout="constrained")
    ax = fig.add_subplot()
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.autoscale(enable=False)  # the limits are set below, from the points
    errors = [_error(p, metric) for p in summary.points]
    times = [float(p.gpu_ms) for p in summary.points]
    floor = error_floor(errors)
    time_floor = min((t for t in times if t > 0 and math.isfinite(t)), default=1.0) / 10

    def xy(position: int) -> tuple[float, float]:
        e, t = errors[position], times[position]
        return (t if t > 0 else time_floor), (e if e > 0 else floor)

    drawable = [
        i
        for i in range(len(summary.points))
        if math.isfinite(errors[i]) and math.isfinite(times[i])
    ]
    series = list(dict.fromkeys(summary.points[i].series for i in drawable))
    for number, name in enumerate(series):
        members = [i for i in drawable if summary.points[i].series == name]
        xs, ys = zip(*(xy(i) for i in members), strict=True)
        ax.scatter(
            xs, ys, marker=_MARKERS[number % len(_MARKERS)], s=50, label=_mpl_text(name), zorder=3
        )
    front = [i for i in summary.pareto if i in drawable]
    if front:
        xs, ys = zip(*(xy(i) for i in front), strict=True)
        ax.step(xs, ys, where="post", color="black", lw=1.2, alpha=0.7, label="Pareto front")
        for i in front:
            ax.annotate(
                _mpl_text(summary.points[i].name),
                xy(i),
                xytext=(6, 6),
                textcoords="offset points",
                fontsize=8,
            )
    if summary.recommended is not None and summary.recommended in drawable:
        p = summary.points[summary.recommended]
        x, y = xy(summary.recommended)
        ax.scatter(
            [x],
            [y],
            s=320,
            facecolors="none",
            edgecolors="red",
            linewidths=2,
            zorder=4,
            label=_mpl_text(f"recommended: {p.name}"),
        )
    budget_y = summary.budget if summary.budget > 0 else floor
    budget_label = f"budget: {label} <= {summary.budget:g}"
    if summary.budget <= 0:
        budget_label += f" (drawn at {floor:.1e})"
    ax.axhline(budget_y, color="tab:red", ls="--", lw=1, label=budget_label)
    ax.annotate(
        budget_label,
        (1.0, budget_y),
        xycoords=("axes fraction", "data"),
        xytext=(-4, 3),
        textcoords="offset points",
        ha="right",
        va="bottom",
        fontsize=9,
        color="tab:red",
    )
    ylabel = f"{label} against the reference"
    if any(e == 0 for e in errors):
        ax.axhline(floor, color="grey", ls=":", lw=1, label=f"{label} = 0, drawn at {floor:.1e}")
        ylabel += f" (0 drawn at {floor:.1e})"
    if not drawable:
        ax.text(0.5, 0.5, "no points", transform=ax.transAxes, ha="center", va="center")
    xlabel = "GPU ms (median of the repeats)"
    if any(t <= 0 for t in times):
        xlabel += f" (0 drawn at {time_floor:.1e})"
    ax.set_xlabel(xlabel)
    # Limits set here rather than autoscaled: one point, or no point but the budget line, would
    # give matplotlib an empty range (and a warning).
    drawn = [xy(i) for i in drawable]
    xs_all = [x for x, _ in drawn] or [1.0, 100.0]
    ys_all = [y for _, y in drawn] + [budget_y]
    ax.set_xlim(min(xs_all) / 1.5, max(xs_all) * 1.5)
    ax.set_ylim(min(ys_all) / 2, max(ys_all) * 2)
    ax.set_ylabel(ylabel)
    ax.set_title(_mpl_text(f"{summary.scene} on {summary.device}"))
    ax.grid(True, which="both", alpha=0.25)
    # Times as plain numbers (5, 10, 20), not 5 x 10^0.
    ax.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    ax.xaxis.set_minor_formatter(LogFormatter(labelOnlyBase=False, minor_thresholds=(2, 0.4)))
    fig.legend(loc="outside right upper", fontsize=9)
    path = Path(out_dir) / "pareto.png"
    with _atomic(path) as temporary:
        fig.savefig(temporary, format="png", dpi=100)
    return path


# ---------------------------------------------------------------------------------------------
# contact.png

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

    short = _short_keys(list(p.values))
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
        f"{ms} ms  {_metric_label(metric)} {_error(p, metric):.3g}"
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
    with _atomic(path) as temporary:
        if not sheet.write(str(temporary), oiio.UINT8, "png"):
            raise OSError(f"cannot write {path}: {sheet.geterror()}")
    return path


# ---------------------------------------------------------------------------------------------
# Flipbooks


def straight_srgb8(premultiplied: F32) -> npt.NDArray[np.uint8]:
    """Linear premultiplied RGBA as 8-bit sRGB with straight alpha, as the runner's previews:
    rgb divided by alpha where alpha > 0, sRGB-encoded (clamped to [0, 1]); alpha linear."""
    rgba = np.nan_to_num(np.asarray(premultiplied, dtype=np.float64), nan=0.0, posinf=0.0)
    alpha = rgba[..., 3:4]
    safe = np.where(alpha > 0, alpha, 1.0)
    rgb = np.where(alpha > 0, rgba[..., :3] / safe, rgba[..., :3])
    out = np.concatenate([linear_to_srgb(rgb), np.clip(alpha, 0.0, 1.0)], axis=-1)
    return (out * 255 + 0.5).astype(np.uint8)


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
    images = [_read_exr(out_dir / p.exr) for p in frames]
    frame_h, frame_w = images[0].shape[:2]
    for p, image in zip(frames, images, strict=True):
        if image.shape[:2] != (frame_h, frame_w):
            raise ValueError(
                f"flipbook frames differ in size: {frames[0].name} ({frames[0].exr}) is "
                f"{frame_w}x{frame_h}, {p.name} ({p.exr}) is {image.shape[1]}x{image.shape[0]}"
            )
    n = len(frames)
    columns = math.ceil(math.sqrt(n))
    rows = math.ceil(n / columns)
    width, height = columns * frame_w, rows * frame_h
    atlas = np.zeros((height, width, 4), dtype=np.float32)
    cells = []
    for number, (p, image) in enumerate(zip(frames, images, strict=True)):
        row, column = divmod(number, columns)
        x, y = column * frame_w, row * frame_h
        atlas[y : y + frame_h, x : x + frame_w] = image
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
                "x": x,
                "y": y,
                "width": frame_w,
                "height": frame_h,
                "uv": [x / width, y / height, (x + frame_w) / width, (y + frame_h) / height],
            }
        )
    exr_path, png_path, json_path = (out_dir / f"{stem}.{ext}" for ext in ("exr", "png", "json"))
    _write_exr(exr_path, atlas)
    with _atomic(png_path) as temporary:
        Image.fromarray(straight_srgb8(atlas), "RGBA").save(temporary, format="PNG")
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
        "png": png_path.name,
        "origin": "top-left",
        "uv_note": "uv = [u0, v0, u1, v1], normalised, v growing downwards from the top-left",
        "frames": cells,
    }
    _write_text(json_path, json.dumps(index, indent=2) + "\n")
    return [exr_path, png_path, json_path]


# ---------------------------------------------------------------------------------------------
# report.md and report.html


def _point_row(summary: SweepSummary, position: int) -> dict[str, str]:
    """The all-points table's cells of one point, as text."""
    p = summary.points[position]
    mark = ("★" if position in summary.pareto else "") + (
        " recommended" if position == summary.recommended else ""
    )
    cells = {"front": mark.strip(), "name": p.name}
    for k in summary.params:
        cells[k] = format_value(p.values[k]) if k in p.values else ""
    cells |= {
        "series": p.series,
        "GPU ms": _ms(p.gpu_ms),
        "CPU ms": _ms(p.cpu_ms),
        "Msamples/s": f"{p.samples_per_second / 1e6:.4g}",
        "RMSE": _err(p.rmse),
        "max abs": _err(p.max_abs),
        "FLIP": _err(p.flip),
    }
    return cells


def _front_row(summary: SweepSummary, position: int) -> dict[str, str]:
    p = summary.points[position]
    label = _metric_label(summary.budget_metric)
    cells = {"name": p.name}
    cells |= {k: format_value(p.values[k]) if k in p.values else "" for k in summary.params}
    cells |= {
        "series": p.series,
        "GPU ms": _ms(p.gpu_ms),
        label: _err(_error(p, summary.budget_metric)),
        "within budget": "yes" if _error(p, summary.budget_metric) <= summary.budget else "no",
    }
    return cells


def _pictures(out_dir: Path, files: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(caption, relative link) of the pictures among `files` that exist."""
    pictures = []
    for key, caption in (("pareto_png", "Pareto front"), ("contact_png", "Contact sheet")):
        if files.get(key) is not None:
            pictures.append((caption, _relative(Path(files[key]), out_dir)))
    for path in map(Path, files.get("flipbook") or []):
        if path.suffix == ".png":
            pictures.append((_flipbook_caption(path), _relative(path, out_dir)))
    return pictures


def _flipbook_caption(png: Path) -> str:
    """ "Flipbook of volume.time (render.steps = 16)", from the flipbook's JSON beside it."""
    try:
        index = json.loads(png.with_suffix(".json").read_text(encoding="utf-8"))
        group = ", ".join(f"{k} = {format_value(v)}" for k, v in index["group"].items())
        frames = len(index["frames"])
        return f"Flipbook of {index['time_key']}, {frames} frames" + (
            f" ({group})" if group else ""
        )
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return f"Flipbook {png.stem}"


def _header_items(summary: SweepSummary) -> list[tuple[str, str]]:
    label = _metric_label(summary.budget_metric)
    resumed = sum(p.resumed for p in summary.points)
    how = "zipped" if summary.zip else "grid"
    return [
        ("scene", summary.scene),
        ("device", summary.device),
        ("driver", summary.driver),
        ("swept", f"{', '.join(summary.params)} ({how}, {len(summary.points)} points)"),
        ("repeats", f"{summary.repeat} (GPU ms is the median)"),
        ("reference", summary.reference),
        ("budget", f"{label} <= {summary.budget:g}"),
        ("resumed", f"{resumed} point(s) reused from an earlier run") if resumed else ("", ""),
    ]


_MD_SPECIAL = re.compile(r"([\\`*<>|])")


def _md(text: str) -> str:
    """Text for markdown, on one line, with the characters that could start a tag, code,
    emphasis or end a table cell backslash-escaped (CommonMark shows them as they are)."""
    return _MD_SPECIAL.sub(r"\\\1", " ".join(str(text).split()))


def _md_alt(text: str) -> str:
    """Text for a markdown image's [alt text]: brackets escaped as well."""
    return _md(text).replace("[", r"\[").replace("]", r"\]")


def _md_table(rows: Sequence[Mapping[str, str]], links: Sequence[str] | None = None) -> str:
    if not rows:
        return "(none)\n"
    header = list(rows[0])
    if links is not None:
        header.append("png")
    lines = [
        "| " + " | ".join(_md(h) for h in header) + " |",
        "|" + " --- |" * len(header),
    ]
    for number, row in enumerate(rows):
        cells = [_md(v) for v in row.values()]
        if links is not None:
            cells.append(f"[png]({quote(links[number])})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_markdown(out_dir: Path, summary: SweepSummary, files: Mapping[str, Any]) -> Path:
    """out_dir/report.md: the header, the recommendation, the skipped points, the Pareto front,
    every point (★ on the front) and the pictures among `files`, linked relatively."""
    out_dir = Path(out_dir)
    parts = [f"# Sweep of {_md(summary.scene)}\n"]
    for key, value in _header_items(summary):
        if key:
            parts.append(f"- **{key}**: {_md(value)}")
    if summary.reference_exr:
        parts.append(
            f"- **reference image**: [{_md(summary.reference_exr)}]({quote(summary.reference_exr)})"
        )
    parts.append(f"\n**{_md(recommendation_text(summary))}**\n")
    if summary.skipped:
        parts.append(f"## Skipped ({len(summary.skipped)})\n")
        parts += [f"- {_md(line)}" for line in summary.skipped]
        parts.append("")
    parts.append(f"## Pareto front ({len(summary.pareto)} points)\n")
    parts.append(_md_table([_front_row(summary, i) for i in summary.pareto]))
    parts.append(f"## All points ({len(summary.points)})\n")
    rows = [_point_row(summary, i) for i in range(len(summary.points))]
    parts.append(_md_table(rows, [p.png for p in summary.points]))
    pictures = _pictures(out_dir, files)
    if pictures:
        parts.append("## Pictures\n")
        parts += [
            f"### {_md(caption)}\n\n![{_md_alt(caption)}]({quote(link)})\n"
            for caption, link in pictures
        ]
    return _write_text(out_dir / "report.md", "\n".join(parts).rstrip("\n") + "\n")


_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em; color: #222; background: #fafafa; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
dl { display: grid; grid-template-columns: max-content auto; gap: 0.2em 1em; }
dt { font-weight: bold; } dd { margin: 0; }
.recommendation { font-weight: bold; padding: 0.6em; background: #fff3e0;
  border-left: 4px solid #ff9900; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; } td.text { text-align: left; }
tr.recommended td { background: #fff3e0; font-weight: bold; }
figure { margin: 1em 0; } img { max-width: 100%; border: 1px solid #ccc; }
"""


def _html_table(
    table_id: str,
    rows: Sequence[Mapping[str, str]],
    recommended: Sequence[bool],
    links: Sequence[str] | None = None,
) -> str:
    e = html.escape
    if not rows:
        return f'<p id="{table_id}">(none)</p>'
    header = list(rows[0]) + (["png"] if links is not None else [])
    out = [f'<table id="{table_id}">', "<thead><tr>"]
    out += [f"<th>{e(h)}</th>" for h in header]
    out.append("</tr></thead>\n<tbody>")
    numeric = {"GPU ms", "CPU ms", "Msamples/s", "RMSE", "max abs", "FLIP"}
    for number, row in enumerate(rows):
        attributes = ' class="recommended"' if recommended[number] else ""
        cells = [
            f"<td>{e(v)}</td>" if k in numeric else f'<td class="text">{e(v)}</td>'
            for k, v in row.items()
        ]
        if links is not None:
            href = e(quote(links[number]))
            cells.append(f'<td class="text"><a href="{href}">png</a></td>')
        out.append(f"<tr{attributes}>{''.join(cells)}</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def write_html(out_dir: Path, summary: SweepSummary, files: Mapping[str, Any]) -> Path:
    """out_dir/report.html: report.md's content as one self-contained page (inline CSS, every
    text escaped, relative links)."""
    e = html.escape
    out_dir = Path(out_dir)
    title = f"Sweep of {summary.scene}"
    body = [f"<h1>{e(title)}</h1>", "<dl>"]
    for key, value in _header_items(summary):
        if key:
            body.append(f"<dt>{e(key)}</dt><dd>{e(value)}</dd>")
    if summary.reference_exr:
        href = e(quote(summary.reference_exr))
        body.append(
            f'<dt>reference image</dt><dd><a href="{href}">{e(summary.reference_exr)}</a></dd>'
        )
    body.append("</dl>")
    body.append(f'<p class="recommendation">{e(recommendation_text(summary))}</p>')
    if summary.skipped:
        body.append(f"<h2>Skipped ({len(summary.skipped)})</h2>")
        body.append("<ul>" + "".join(f"<li>{e(line)}</li>" for line in summary.skipped) + "</ul>")
    body.append(f"<h2>Pareto front ({len(summary.pareto)} points)</h2>")
    body.append(
        _html_table(
            "front",
            [_front_row(summary, i) for i in summary.pareto],
            [i == summary.recommended for i in summary.pareto],
        )
    )
    body.append(f"<h2>All points ({len(summary.points)})</h2>")
    positions = range(len(summary.points))
    body.append(
        _html_table(
            "points",
            [_point_row(summary, i) for i in positions],
            [i == summary.recommended for i in positions],
            [p.png for p in summary.points],
        )
    )
    pictures = _pictures(out_dir, files)
    if pictures:
        body.append("<h2>Pictures</h2>")
        for caption, link in pictures:
            body.append(
                f'<figure><a href="{e(quote(link))}"><img src="{e(quote(link))}" '
                f'alt="{e(caption)}"></a><figcaption>{e(caption)}</figcaption></figure>'
            )
    page = (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{e(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )
    return _write_text(out_dir / "report.html", page)


# ---------------------------------------------------------------------------------------------


def write_report(out_dir: Path, summary: SweepSummary) -> dict[str, Any]:
    """Every report file of the sweep in `out_dir`: results.csv, pareto.png, contact.png, the
    flipbooks (when volume.time is swept), report.md and report.html. Returns their paths:
    results_csv, report_md, report_html, pareto_png, contact_png and flipbook (a list)."""
    out_dir = Path(out_dir)
    files: dict[str, Any] = {
        "results_csv": write_results_csv(out_dir, summary),
        "pareto_png": write_pareto_png(out_dir, summary),
        "contact_png": write_contact_sheet(out_dir, summary),
        "flipbook": write_flipbook(out_dir, summary),
    }
    files["report_md"] = write_markdown(out_dir, summary, files)
    files["report_html"] = write_html(out_dir, summary, files)
    return files
