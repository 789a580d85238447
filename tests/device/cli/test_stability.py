"""`vkvol stability` end to end: the shaders' hard cases run on the device (`vkvol-runner probe`)
against fp64 references, every one passing, and the report it writes naming each case."""

from __future__ import annotations

import time
from pathlib import Path

from support.runner import run_cli


def test_every_hard_case_passes_and_the_report_says_so(runner: Path, tmp_path: Path) -> None:
    done = run_cli("stability", "--out", tmp_path, runner=runner)
    assert done.returncode == 0, done.describe()
    report = (tmp_path / "stability.md").read_text()
    assert "**FAIL**" not in report
    rows = [line for line in report.splitlines() if line.startswith("| ray-box")]
    assert len(rows) >= 15
    random_rays = next(r for r in rows if "random rays aimed at edges and corners" in r)
    assert "1000000 rays, 0 false misses, 0 NaN outputs" in random_rays
    for must in (
        "noise(3.14, 42.0, 7.0) = 0.13691995878400012",
        "tau = 10, 10000 steps",
        "tau = 50, 100000 steps",
        "sigma * dt = 1e-8",
        "midpoint order on the quadratic ramp",
        "turbulence at time 100000",
        "NaN or Inf in the ray",
    ):
        assert must in report, must


def test_random_rays_out_of_bounds_are_a_usage_error(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    for bad, why in (
        ("-5", "-5: must be 0 to 1000000 (MAX_RANDOM_RAYS)"),
        ("1e9", "1e9: must be 0 to 1000000 (MAX_RANDOM_RAYS)"),
        ("1000001", "1000001: must be 0 to 1000000 (MAX_RANDOM_RAYS)"),
        ("lots", "'lots' is not a whole number of rays; give 0 to 1000000 (MAX_RANDOM_RAYS)"),
    ):
        done = run_cli("stability", "--out", out, "--random-rays", bad, runner=runner)
        assert done.returncode == 2, done.describe()
        last = done.stderr.splitlines()[-1]
        assert last == f"vkvol stability: error: argument --random-rays: {why}", done.stderr
        assert "Traceback" not in done.stderr and not out.exists()


def test_an_out_folder_that_cannot_be_made_is_one_line_before_any_probe(
    runner: Path, tmp_path: Path
) -> None:
    blocker = tmp_path / "a-file"  # as root nothing is read-only: a file where a folder goes
    blocker.write_text("not a folder")
    started = time.monotonic()
    done = run_cli("stability", "--out", blocker / "out", runner=runner)
    assert done.returncode == 1, done.describe()
    assert done.stderr == (
        f"vkvol: error: cannot write into {blocker / 'out'}: {blocker} is a file, not a folder\n"
    )
    assert time.monotonic() - started < 20, "refused before the suites run"
