"""What a sweep report shows: each point's result, the sweep's summary, and how values, times
and errors are written in every file of the report."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "METRIC_LABELS",
    "PointResult",
    "SweepSummary",
    "assignments",
    "error_text",
    "format_value",
    "metric_label",
    "ms_text",
    "point_error",
    "recommendation_text",
    "relative_link",
    "short_keys",
]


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
    failed: list[str]  # one line per point that failed alone (its loops cut short), and why
    pareto: list[int]  # positions in `points` on the Pareto front, sorted by time
    recommended: int | None  # position in `points` of the cheapest point within the budget


METRIC_LABELS = {"flip": "FLIP", "rmse": "RMSE", "max_abs": "max abs"}


def metric_label(metric: str) -> str:
    return METRIC_LABELS.get(metric, metric)


def point_error(point: PointResult, metric: str) -> float:
    if metric not in METRIC_LABELS:
        raise ValueError(f"unknown budget metric {metric!r}: expected flip, rmse or max_abs")
    return float(getattr(point, metric))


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


def csv_value(value: Any) -> str:
    """A swept value in results.csv: strings as they are, everything else as TOML."""
    return value if isinstance(value, str) else format_value(value)


def ms_text(value: float) -> str:
    """Milliseconds to four significant digits, without an exponent above 1000."""
    if not math.isfinite(value):
        return str(value)
    return f"{value:.0f}" if abs(value) >= 1000 else f"{value:.4g}"


def error_text(value: float) -> str:
    return f"{value:.4g}"


def assignments(point: PointResult) -> str:
    return ", ".join(f"{k} = {format_value(v)}" for k, v in point.values.items())


def short_keys(keys: Sequence[str]) -> dict[str, str]:
    """The last component of each dotted key, or the whole key where two share it."""
    last = [k.rsplit(".", 1)[-1] for k in keys]
    return {k: s if last.count(s) == 1 else k for k, s in zip(keys, last, strict=True)}


def recommendation_text(summary: SweepSummary) -> str:
    """One line: the cheapest point within the budget, its values, GPU time and error; or that
    none is within it, and the most accurate point with its error and time."""
    metric = summary.budget_metric
    label = metric_label(metric)
    if summary.recommended is not None:
        p = summary.points[summary.recommended]
        where = f" ({assignments(p)})" if p.values else ""
        return (
            f"recommended: {p.name}{where}: {ms_text(p.gpu_ms)} ms GPU, "
            f"{label} {error_text(point_error(p, metric))} <= {summary.budget:g}"
        )
    if not summary.points:
        return f"recommended: none: the sweep has no points (budget {label} <= {summary.budget:g})"
    best = min(summary.points, key=lambda p: (point_error(p, metric), p.gpu_ms))
    where = f" ({assignments(best)})" if best.values else ""
    return (
        f"recommended: none within the budget {label} <= {summary.budget:g}; the most accurate "
        f"point is {best.name}{where}: {label} {error_text(point_error(best, metric))}, "
        f"{ms_text(best.gpu_ms)} ms GPU"
    )


def relative_link(path: Path, out_dir: Path) -> str:
    """`path` relative to `out_dir`, with forward slashes, for links."""
    return Path(os.path.relpath(path, out_dir)).as_posix()
