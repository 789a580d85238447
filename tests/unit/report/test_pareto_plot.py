"""pareto.png (`vkvol.report.plot`): GPU time against error, with points of error 0 and a budget
of 0 drawn on a log axis above a floor."""

from __future__ import annotations

from pathlib import Path

import pytest
from PIL import Image
from vkvol.report import (
    SweepSummary,
    error_floor,
    write_pareto_png,
)


def test_pareto_png_with_a_zero_error(tmp_path: Path, grid: SweepSummary) -> None:
    assert grid.points[3].flip == 0.0
    path = write_pareto_png(tmp_path, grid)
    with Image.open(path) as image:
        image.verify()
    with Image.open(path) as image:
        assert image.format == "PNG" and image.size == (1200, 800)
    assert error_floor([0.0, 0.004, 0.08]) == pytest.approx(0.0004)
    # Every error 0 and a budget of 0: the floor is 1e-6 and nothing breaks.
    for p in grid.points:
        p.flip = 0.0
    grid.budget = 0.0
    assert error_floor([p.flip for p in grid.points]) == 1e-6
    with Image.open(write_pareto_png(tmp_path / "zeros", grid)) as image:
        assert image.size == (1200, 800)
    assert not list(tmp_path.glob(".*tmp*")), "a temporary file was left behind"
