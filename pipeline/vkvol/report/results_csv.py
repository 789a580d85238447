"""`results.csv`: one row per point, the swept values as TOML writes them, numbers at full
precision."""

from __future__ import annotations

import csv
from pathlib import Path

from ..files import atomic_path
from .summary import SweepSummary, csv_value

__all__ = ["FIXED_COLUMNS_AFTER", "FIXED_COLUMNS_BEFORE", "results_columns", "write_results_csv"]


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
    with atomic_path(path) as temporary, open(temporary, "w", encoding="utf-8", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(results_columns(summary))
        for position, p in enumerate(summary.points):
            swept = [csv_value(p.values[k]) if k in p.values else "" for k in summary.params]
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
