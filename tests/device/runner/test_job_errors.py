"""Bad jobs straight to the runner: exit 2 and a message naming the fault by its JSON path (or
the image and key whose reference is missing), with no output left behind; usage errors exit 1.
The positive twin renders the same job unchanged, so that each case fails for its own reason."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from support.jobs import job_dict, kind_id, shader_source
from support.paths import SCENES
from support.runner import (
    assert_runner_error,
    render_job,
    render_job_failing,
    run_runner,
)
from vkvol.scene import load_scene

EXIT_BAD_INPUT = 2


def small_job(job_dir: Path) -> dict[str, Any]:
    """The box's job, 16 x 12, its files staged into job_dir (where its job.json goes)."""
    scene = load_scene(SCENES / "homogeneous-box.toml", ["image.width=16", "image.height=12"])
    return job_dict(scene, "homogeneous-box", job_dir)


def test_the_valid_small_job_renders(runner: Path, tmp_path: Path) -> None:
    render = render_job(small_job(tmp_path), tmp_path, runner=runner)
    assert sorted(p.name for p in render.out_dir.iterdir()) == [
        "homogeneous-box.exr", "homogeneous-box.png", "manifest.json",
    ]  # fmt: skip


def test_invalid_json(runner: Path, tmp_path: Path) -> None:
    completed = render_job_failing('{"version": 2, "images": [', tmp_path, runner=runner)
    assert_runner_error(completed, EXIT_BAD_INPUT)
    assert "json" in completed.stderr.lower(), completed.describe()


def test_unknown_key_names_json_path(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path)
    job["images"][0]["volume"]["densty"] = 1.0
    completed = render_job_failing(job, tmp_path, runner=runner)
    assert_runner_error(completed, EXIT_BAD_INPUT, "images[0].volume.densty")


def test_bad_value_names_json_path(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path)
    job["images"][0]["render"]["steps"] = 0
    completed = render_job_failing(job, tmp_path, runner=runner)
    assert_runner_error(completed, EXIT_BAD_INPUT, "images[0].render.steps")


def test_a_module_that_samples_a_ramp_the_image_does_not_name(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path)
    job["images"][0]["shader"]["defines"]["VKVOL_VOLUME_KIND"] = str(kind_id("fireball"))
    job["luts"] = {"gradient": [[1, 1, 1, 1], [0, 0, 0, 0]]}  # there, but not named by the image
    completed = render_job_failing(job, tmp_path, runner=runner)
    assert_runner_error(
        completed, EXIT_BAD_INPUT, "reads a colour ramp (volume.lut), but the image names none"
    )


def test_a_technique_with_the_wrong_stages_is_named(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path)
    job["images"][0]["technique"] = "fragment"
    job["images"][0]["shader"]["source"] = shader_source("compute")
    completed = render_job_failing(job, tmp_path, runner=runner)
    assert_runner_error(
        completed,
        EXIT_BAD_INPUT,
        "images[0].shader: technique fragment needs a vertex and a fragment shader",
    )


@pytest.mark.parametrize("args", [[], ["render"], ["render", "job.json"]])
def test_usage_errors_exit_1(runner: Path, args: list[str]) -> None:
    completed = run_runner(*args, runner=runner)
    assert completed.returncode == 1, completed.describe()
