"""results.csv (`vkvol.report.results_csv`): a row per point with its swept values as TOML, its
times and errors, and whether it is on the front or recommended."""

from __future__ import annotations

import csv
from pathlib import Path

from support.sweep_summary import make_summary
from vkvol.report import (
    SweepSummary,
    write_results_csv,
)


def test_results_csv(tmp_path: Path, grid: SweepSummary) -> None:
    path = write_results_csv(tmp_path, grid)
    assert path == tmp_path / "results.csv"
    with open(path, newline="", encoding="utf-8") as file:
        reader = csv.DictReader(file)
        rows = list(reader)
        assert reader.fieldnames == [
            "index", "name", "volume.time", "render.steps", "render.jitter", "series",
            "technique", "gpu_ms", "cpu_ms", "samples", "samples_per_second", "rmse", "max_abs",
            "flip", "pareto", "recommended", "resumed", "shader_hash", "exr", "png",
        ]  # fmt: skip
    assert len(rows) == len(grid.points) == 6
    assert [r["name"] for r in rows] == [f"p{i:04d}" for i in range(6)]
    assert [r["render.steps"] for r in rows] == ["16", "32"] * 3
    assert [r["volume.time"] for r in rows] == ["0.0", "0.0", "0.5", "0.5", "1.0", "1.0"]
    assert {r["render.jitter"] for r in rows} == {"true"}
    # Fronts: 5 ms/0.08, 9 ms/0.02, 12.5 ms/0.004, 20 ms/0.
    assert [int(r["pareto"]) for r in rows] == [1, 1, 1, 1, 0, 0]
    assert [int(r["recommended"]) for r in rows] == [0, 0, 1, 0, 0, 0]
    assert [int(r["resumed"]) for r in rows] == [0, 1, 0, 0, 0, 0]
    assert float(rows[3]["flip"]) == 0.0 and float(rows[2]["gpu_ms"]) == grid.points[2].gpu_ms
    assert rows[4]["png"] == "points/p0004.png" and rows[4]["shader_hash"] == "sh4"

    # Lists as TOML arrays, strings bare.
    other = make_summary(
        tmp_path / "other", {"camera.eye": [[0, 0, 3.5]], "render.technique": ["slices"]}
    )
    with open(write_results_csv(tmp_path / "other", other), newline="", encoding="utf-8") as f:
        (row,) = list(csv.DictReader(f))
    assert row["camera.eye"] == "[0, 0, 3.5]" and row["render.technique"] == "slices"
