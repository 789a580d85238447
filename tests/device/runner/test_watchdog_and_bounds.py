"""The runner never waits for ever and never takes a size it cannot honour: a render past
--timeout stops with exit code 6 (distinct from a crash, with no output left behind), bad
--timeout values are usage errors, the output folder is proved writable before the device is
touched, and a probe's buffers must hold a whole number of words per case."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.images import outputs_in
from support.jobs import job_dict
from support.paths import SCENES, SHADERS
from support.runner import (
    Completed,
    assert_runner_error,
    render_job_failing,
    run_cli,
    run_runner,
    write_job_file,
)
from vkvol.scene import load_scene

EXIT_USAGE, EXIT_BAD_INPUT, EXIT_TIMEOUT = 1, 2, 6


def heavy_job(job_dir: Path) -> dict[str, Any]:
    """A fireball far too large to render in a fraction of a second on lavapipe."""
    sets = ["image.width=1024", "image.height=1024", "render.steps=2000"]
    return job_dict(load_scene(SCENES / "fireball.toml", sets), "fireball", job_dir)


def test_a_render_past_its_timeout_stops_with_its_own_exit_code(
    runner: Path, tmp_path: Path
) -> None:
    started = time.monotonic()
    completed = render_job_failing(heavy_job(tmp_path), tmp_path, "--timeout", "0.3", runner=runner)
    assert_runner_error(
        completed, EXIT_TIMEOUT, "images[0] (fireball)", "did not finish within 0.3 s"
    )
    # It stopped at the timeout, not after the render (several seconds on 2 cores).
    assert time.monotonic() - started < 30


def test_the_cli_passes_the_timeout_and_names_it(runner: Path, tmp_path: Path) -> None:
    sets = ["--set", "image.width=1024", "--set", "image.height=1024", "--set", "render.steps=2000"]
    out = tmp_path / "out"
    done = run_cli("render", SCENES / "fireball.toml", "--out", out, *sets, "--timeout", "0.3",
                   runner=runner)  # fmt: skip
    assert done.returncode == EXIT_TIMEOUT, done.describe()
    assert "exit code 6 (a render ran past --timeout)" in done.stderr
    assert outputs_in(out) == []


@pytest.mark.parametrize("value", ["0", "-1", "nan", "1e9", "soon"])
def test_a_bad_timeout_is_a_usage_error(runner: Path, tmp_path: Path, value: str) -> None:
    job = tmp_path / "job.json"
    job.write_text("{}")
    completed = run_runner("render", job, "--out", tmp_path / "out", "--timeout", value,
                           runner=runner)  # fmt: skip
    assert completed.returncode == EXIT_USAGE, completed.describe()
    assert "--timeout" in completed.stderr


def test_the_output_folder_is_checked_before_the_device(runner: Path, tmp_path: Path) -> None:
    """A folder that cannot be made is named, even with a device selector that matches none:
    nothing of the device was tried first."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    job = tmp_path / "job"
    path = write_job_file(job_dict(load_scene(SCENES / "homogeneous-box.toml"), "box", job), job)
    completed = run_runner("render", path, "--out", blocker / "out", "--device", "no-such-gpu",
                           runner=runner)  # fmt: skip
    assert_runner_error(completed, EXIT_BAD_INPUT, f"{blocker / 'out'}: cannot create")


PROBE = SHADERS / "probes" / "ray_box.comp.glsl"


def probe(
    runner: Path, tmp_path: Path, cases: int, output_bytes: int, input_bytes: int
) -> Completed:
    source = tmp_path / "in.bin"
    np.zeros(input_bytes // 4, np.float32).tofile(source)
    return run_runner(
        "probe", PROBE, "-I", SHADERS / "include", "-I", SHADERS, "--input", source, "--output",
        tmp_path / "out.bin", "--cases", cases, "--output-bytes", output_bytes, runner=runner,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("cases", "output_bytes", "input_bytes", "named"),
    [
        (100, 0, 6400, "--output-bytes is 0 bytes"),
        (100, 16, 6400, "--output-bytes is 16 bytes"),
        (100, 1601, 6400, "--output-bytes is 1601 bytes"),
        (100, 1600, 0, "(--input) is 0 bytes"),
        (100, 1600, 3200 + 4, "(--input) is 3204 bytes"),
        (0, 16, 16, "--cases 0: must be 1 to"),
    ],
)
def test_a_probe_whose_sizes_do_not_fit_its_cases_is_refused(
    runner: Path, tmp_path: Path, cases: int, output_bytes: int, input_bytes: int, named: str
) -> None:
    completed = probe(runner, tmp_path, cases, output_bytes, input_bytes)
    assert_runner_error(completed, EXIT_BAD_INPUT, named)
    assert not (tmp_path / "out.bin").exists()
