"""The sweep summary's words (`vkvol.report.summary`): values written as TOML, and the
recommendation: the cheapest point within the budget, or the most accurate when none is."""

from __future__ import annotations

import math
from pathlib import Path

from support.sweep_summary import GRID, make_summary
from vkvol.report import (
    SweepSummary,
    format_value,
    recommendation_text,
)


def test_values_are_formatted_as_toml() -> None:
    assert format_value(True) == "true" and format_value(False) == "false"
    assert format_value("slices") == '"slices"' and format_value('a"b') == '"a\\"b"'
    assert format_value([0, 0, 3.5]) == "[0, 0, 3.5]" and format_value(32) == "32"
    assert format_value(2.0) == "2.0" and format_value(math.inf) == "inf"


def test_recommendation_text(tmp_path: Path, grid: SweepSummary) -> None:
    # The cheapest within FLIP 0.01 is p0002 (12.5 ms, 0.004): time 0.5, steps 16.
    assert grid.recommended == 2
    assert recommendation_text(grid) == (
        "recommended: p0002 (volume.time = 0.5, render.steps = 16, render.jitter = true): "
        "12.5 ms GPU, FLIP 0.004 <= 0.01"
    )
    strict = make_summary(tmp_path / "strict", GRID, budget=-1.0)
    assert strict.recommended is None
    text = recommendation_text(strict)
    assert text.startswith("recommended: none within the budget FLIP <= -1")
    # The most accurate point is p0003 with FLIP exactly 0.
    assert "p0003 (volume.time = 0.5, render.steps = 32, render.jitter = true): FLIP 0" in text
    assert text.endswith("20 ms GPU")
