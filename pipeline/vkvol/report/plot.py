"""`pareto.png`: GPU time against error on log-log axes, one marker series per technique and
feature set, the Pareto front, the budget and the recommended point (matplotlib)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..files import atomic_path
from .summary import SweepSummary, metric_label, point_error

__all__ = ["PARETO_SIZE", "error_floor", "write_pareto_png"]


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


class _Plot:
    """Where each point goes on the log-log axes: errors and times of 0 drawn at a floor a
    decade below the smallest positive one."""

    def __init__(self, summary: SweepSummary) -> None:
        self.summary = summary
        self.label = metric_label(summary.budget_metric)
        self.errors = [point_error(p, summary.budget_metric) for p in summary.points]
        self.times = [float(p.gpu_ms) for p in summary.points]
        self.floor = error_floor(self.errors)
        positive = (t for t in self.times if t > 0 and math.isfinite(t))
        self.time_floor = min(positive, default=1.0) / 10
        self.drawable = [
            i
            for i in range(len(summary.points))
            if math.isfinite(self.errors[i]) and math.isfinite(self.times[i])
        ]
        self.budget_y = summary.budget if summary.budget > 0 else self.floor

    def xy(self, position: int) -> tuple[float, float]:
        e, t = self.errors[position], self.times[position]
        return (t if t > 0 else self.time_floor), (e if e > 0 else self.floor)


def _points(ax: Any, plot: _Plot) -> None:
    """A marker series per technique and feature set, the front as a step line with its names,
    the recommended point ringed."""
    summary = plot.summary
    series = list(dict.fromkeys(summary.points[i].series for i in plot.drawable))
    for number, name in enumerate(series):
        members = [i for i in plot.drawable if summary.points[i].series == name]
        xs, ys = zip(*(plot.xy(i) for i in members), strict=True)
        marker = _MARKERS[number % len(_MARKERS)]
        ax.scatter(xs, ys, marker=marker, s=50, label=_mpl_text(name), zorder=3)
    front = [i for i in summary.pareto if i in plot.drawable]
    if front:
        xs, ys = zip(*(plot.xy(i) for i in front), strict=True)
        ax.step(xs, ys, where="post", color="black", lw=1.2, alpha=0.7, label="Pareto front")
        for i in front:
            name = _mpl_text(summary.points[i].name)
            ax.annotate(name, plot.xy(i), xytext=(6, 6), textcoords="offset points", fontsize=8)
    if summary.recommended is not None and summary.recommended in plot.drawable:
        x, y = plot.xy(summary.recommended)
        label = _mpl_text(f"recommended: {summary.points[summary.recommended].name}")
        ax.scatter(
            [x], [y], s=320, facecolors="none", edgecolors="red", linewidths=2, zorder=4,
            label=label,
        )  # fmt: skip


def _budget(ax: Any, plot: _Plot) -> None:
    """The budget as a dashed line, named at its right end."""
    budget = plot.summary.budget
    text = f"budget: {plot.label} <= {budget:g}"
    if budget <= 0:
        text += f" (drawn at {plot.floor:.1e})"
    ax.axhline(plot.budget_y, color="tab:red", ls="--", lw=1, label=text)
    ax.annotate(
        text,
        (1.0, plot.budget_y),
        xycoords=("axes fraction", "data"),
        xytext=(-4, 3),
        textcoords="offset points",
        ha="right",
        va="bottom",
        fontsize=9,
        color="tab:red",
    )


def _axes(ax: Any, plot: _Plot) -> None:
    """Labels (naming the floors where zeros are drawn), limits, title, grid and tick format."""
    from matplotlib.ticker import FuncFormatter, LogFormatter

    ylabel = f"{plot.label} against the reference"
    if any(e == 0 for e in plot.errors):
        zero = f"{plot.label} = 0, drawn at {plot.floor:.1e}"
        ax.axhline(plot.floor, color="grey", ls=":", lw=1, label=zero)
        ylabel += f" (0 drawn at {plot.floor:.1e})"
    if not plot.drawable:
        ax.text(0.5, 0.5, "no points", transform=ax.transAxes, ha="center", va="center")
    xlabel = "GPU ms (median of the repeats)"
    if any(t <= 0 for t in plot.times):
        xlabel += f" (0 drawn at {plot.time_floor:.1e})"
    ax.set_xlabel(xlabel)
    # Limits set here rather than autoscaled: one point, or no point but the budget line, would
    # give matplotlib an empty range (and a warning).
    drawn = [plot.xy(i) for i in plot.drawable]
    xs_all = [x for x, _ in drawn] or [1.0, 100.0]
    ys_all = [y for _, y in drawn] + [plot.budget_y]
    ax.set_xlim(min(xs_all) / 1.5, max(xs_all) * 1.5)
    ax.set_ylim(min(ys_all) / 2, max(ys_all) * 2)
    ax.set_ylabel(ylabel)
    ax.set_title(_mpl_text(f"{plot.summary.scene} on {plot.summary.device}"))
    ax.grid(True, which="both", alpha=0.25)
    # Times as plain numbers (5, 10, 20), not 5 x 10^0.
    ax.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    ax.xaxis.set_minor_formatter(LogFormatter(labelOnlyBase=False, minor_thresholds=(2, 0.4)))


def write_pareto_png(out_dir: Path, summary: SweepSummary) -> Path:
    """out_dir/pareto.png (1200 x 800): log-log GPU ms against the budget metric, a marker
    series per `series`, the Pareto front as a step line, the recommended point ringed, the
    budget dashed; errors of 0 drawn at `error_floor`, which the legend names."""
    # Imported here: matplotlib is slow to import, and only the plot needs it.
    from matplotlib.figure import Figure

    width, height = PARETO_SIZE
    fig = Figure(figsize=(width / 100, height / 100), dpi=100, layout="constrained")
    ax = fig.add_subplot()
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.autoscale(enable=False)  # the limits are set from the points
    plot = _Plot(summary)
    _points(ax, plot)
    _budget(ax, plot)
    _axes(ax, plot)
    fig.legend(loc="outside right upper", fontsize=9)
    path = Path(out_dir) / "pareto.png"
    with atomic_path(path) as temporary:
        fig.savefig(temporary, format="png", dpi=100)
    return path
