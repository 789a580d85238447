"""`pareto.png`: GPU time against error on log-log axes, one marker series per technique and
feature set, the Pareto front, the budget and the recommended point (matplotlib)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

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


def write_pareto_png(out_dir: Path, summary: SweepSummary) -> Path:
    """out_dir/pareto.png (1200 x 800): log-log GPU ms against the budget metric, a marker
    series per `series`, the Pareto front as a step line, the recommended point ringed, the
    budget dashed; errors of 0 drawn at `error_floor`, which the legend names."""
    # Imported here: matplotlib is slow to import, and only this function needs it.
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter, LogFormatter

    metric = summary.budget_metric
    label = metric_label(metric)
    width, height = PARETO_SIZE
    fig = Figure(figsize=(width / 100, height / 100), dpi=100, layout="constrained")
    ax = fig.add_subplot()
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.autoscale(enable=False)  # the limits are set below, from the points
    errors = [point_error(p, metric) for p in summary.points]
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
    with atomic_path(path) as temporary:
        fig.savefig(temporary, format="png", dpi=100)
    return path
