"""The report tests' fixture: the six-point grid sweep of support.sweep_summary."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.sweep_summary import GRID, make_summary
from vkvol.report import SweepSummary


@pytest.fixture
def grid(tmp_path: Path) -> SweepSummary:
    """time 3 x steps 2 x jitter 1: six points in two groups of three frames."""
    return make_summary(tmp_path, GRID)
