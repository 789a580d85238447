"""Shader errors straight to the runner: a missing file, a syntax error (file and line) and a
missing include are named, exit 2; every image's shaders are compiled before anything is
written, so a bad second image leaves no first."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from support.jobs import job_dict
from support.paths import DATA, SCENES
from support.runner import assert_runner_error, render_job_failing
from vkvol.scene import load_scene

EXIT_BAD_INPUT = 2


def small_job(job_dir: Path, source: Path) -> dict[str, Any]:
    """The box's job, 16 x 12, with another compute shader."""
    scene = load_scene(SCENES / "homogeneous-box.toml", ["image.width=16", "image.height=12"])
    job = job_dict(scene, "homogeneous-box", job_dir)
    job["images"][0]["shader"]["source"] = str(source)
    return job


def syntax_error_line() -> int:
    lines = (DATA / "syntax_error.comp.glsl").read_text().splitlines()
    (line,) = [n for n, text in enumerate(lines, start=1) if "SYNTAX ERROR HERE" in text]
    return line


def test_missing_shader_names_file(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path, tmp_path / "no_such_shader.comp.glsl")
    completed = render_job_failing(job, tmp_path, "--validation", runner=runner)
    assert_runner_error(completed, EXIT_BAD_INPUT, "no_such_shader.comp.glsl")


def test_shader_syntax_error_names_file_and_line(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path, DATA / "syntax_error.comp.glsl")
    completed = render_job_failing(job, tmp_path, "--validation", runner=runner)
    assert_runner_error(completed, EXIT_BAD_INPUT, f"syntax_error.comp.glsl:{syntax_error_line()}")


def test_missing_include_names_it(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path, DATA / "missing_include.comp.glsl")
    completed = render_job_failing(job, tmp_path, "--validation", runner=runner)
    assert_runner_error(completed, EXIT_BAD_INPUT, "vkvol_no_such_header.glsl")


def test_second_image_failing_writes_nothing(runner: Path, tmp_path: Path) -> None:
    scene = load_scene(SCENES / "homogeneous-box.toml", ["image.width=16", "image.height=12"])
    job = job_dict(scene, "homogeneous-box", tmp_path)
    broken = copy.deepcopy(job["images"][0])
    broken["name"] = "broken"
    broken["shader"]["source"] = str(DATA / "syntax_error.comp.glsl")
    job["images"].append(broken)
    completed = render_job_failing(job, tmp_path, "--validation", runner=runner)
    assert_runner_error(completed, EXIT_BAD_INPUT, "syntax_error.comp.glsl")
    assert not (tmp_path / "out" / "homogeneous-box.exr").exists()
