"""Negative tests: bad scenes through the CLI, bad jobs straight to the runner.

Every failure must name the thing at fault and leave no output behind (no half-written files).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path
from typing import Any

import pytest
from support import DATA, REPO_ROOT, SCENES, Completed, job_dict, outputs_in, run, run_cli
from vkvol.scene import load_scene

EXIT_BAD_INPUT = 2


def bad_scene(tmp_path: Path, replace: tuple[str, str], name: str = "bad") -> Path:
    text = (SCENES / "homogeneous-box.toml").read_text()
    old, new = replace
    assert old in text
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def render_cli(runner: Path, scene: Path, out: Path) -> Completed:
    completed = run_cli("render", scene, "--out", out, "--validation", runner=runner)
    assert outputs_in(out) == [], f"a failed render left {outputs_in(out)}"
    return completed


# ---------------------------------------------------------------------------------------------
# Through the CLI: scene errors, exit 2, before the runner is started


def test_misspelt_key_is_named(runner: Path, tmp_path: Path) -> None:
    scene = bad_scene(tmp_path, ("density = 1.5", "densty = 1.5"))
    completed = render_cli(runner, scene, tmp_path / "out")
    assert completed.returncode == EXIT_BAD_INPUT, completed.describe()
    assert f"vkvol: error: {scene}: volume.densty: unknown key" in completed.stderr
    # The missing `density` is a second problem on its own line.
    assert f"vkvol: error: {scene}: volume.density: missing" in completed.stderr


def test_bad_value_is_named(runner: Path, tmp_path: Path) -> None:
    scene = bad_scene(tmp_path, ("steps = 64", "steps = 0"))
    completed = render_cli(runner, scene, tmp_path / "out")
    assert completed.returncode == EXIT_BAD_INPUT, completed.describe()
    assert f"vkvol: error: {scene}: render.steps = 0: must be >= 1" in completed.stderr


def test_bad_set_is_named(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    completed = run_cli(
        "render", SCENES / "homogeneous-box.toml", "--out", out, "--set", "render.stepz=3",
        "--validation", runner=runner,
    )  # fmt: skip
    assert completed.returncode == EXIT_BAD_INPUT, completed.describe()
    assert "render.stepz: unknown key (from --set)" in completed.stderr
    assert outputs_in(out) == []


def test_toml_syntax_error_names_file(runner: Path, tmp_path: Path) -> None:
    scene = bad_scene(tmp_path, ("steps = 64", "steps = = 64"), name="syntax")
    completed = render_cli(runner, scene, tmp_path / "out")
    assert completed.returncode == EXIT_BAD_INPUT, completed.describe()
    assert f"vkvol: error: {scene}: invalid TOML:" in completed.stderr
    assert "line" in completed.stderr


# ---------------------------------------------------------------------------------------------
# Through the CLI: the runner fails, vkvol passes its exit code and its stderr through


def test_runner_failure_passes_through_the_cli(runner: Path, tmp_path: Path) -> None:
    # A checkout whose marcher has a syntax error: the scene is fine, the runner rejects it.
    root = tmp_path / "root"
    shutil.copytree(REPO_ROOT / "shaders", root / "shaders")
    shutil.copy(
        DATA / "syntax_error.comp.glsl", root / "shaders" / "techniques" / "march.comp.glsl"
    )
    out = tmp_path / "out"
    env = dict(os.environ, VKVOL_ROOT=str(root), VKVOL_RUNNER=str(runner))
    command = [sys.executable, "-m", "vkvol", "render", SCENES / "homogeneous-box.toml",
               "--out", out, "--validation"]  # fmt: skip
    completed = run(command, env=env)
    assert completed.returncode == EXIT_BAD_INPUT, completed.describe()
    assert f"march.comp.glsl:{syntax_error_line()}" in completed.stderr, completed.describe()
    assert "vkvol-runner: error:" in completed.stderr
    assert f"vkvol: error: vkvol-runner failed with exit code {EXIT_BAD_INPUT}" in completed.stderr
    assert outputs_in(out) == []


def test_bad_device_exit_code_passes_through(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    args = ["--validation", "--device", "no-such-device-anywhere"]
    job_path = write_job_file(small_job(tmp_path / "direct"), tmp_path / "direct")
    direct = run([runner, "render", job_path, "--out", tmp_path / "direct", *args])
    assert direct.returncode not in (0, 1, 2), direct.describe()
    completed = run_cli("render", SCENES / "homogeneous-box.toml", "--out", out, *args,
                        runner=runner)  # fmt: skip
    assert completed.returncode == direct.returncode, completed.describe()
    assert direct.stderr.strip() in completed.stderr
    assert outputs_in(out) == []


# ---------------------------------------------------------------------------------------------
# The runner directly: bad jobs, exit 2, a message naming the fault


def small_job(job_dir: Path, **shader: Any) -> dict[str, Any]:
    """The box's job, small, its files staged into job_dir (where its job.json goes)."""
    scene = load_scene(SCENES / "homogeneous-box.toml", ["image.width=16", "image.height=12"])
    job = job_dict(scene, "homogeneous-box", job_dir)
    job["images"][0]["shader"].update(shader)
    return job


def write_job_file(job: dict[str, Any], job_dir: Path) -> Path:
    job_dir.mkdir(parents=True, exist_ok=True)
    path = job_dir / "job.json"
    path.write_text(json.dumps(job))
    return path


def render_job(runner: Path, tmp_path: Path, job: dict[str, Any] | str) -> Completed:
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    job_path = tmp_path / "job.json"
    job_path.write_text(job if isinstance(job, str) else json.dumps(job))
    completed = run([runner, "render", job_path, "--out", out, "--validation"])
    assert outputs_in(out) == [], f"a failed render left {outputs_in(out)}"
    return completed


def assert_bad_input(completed: Completed, *fragments: str) -> None:
    assert completed.returncode == EXIT_BAD_INPUT, completed.describe()
    assert "vkvol-runner: error:" in completed.stderr, completed.describe()
    for fragment in fragments:
        assert fragment in completed.stderr, f"{fragment!r} not named\n{completed.describe()}"


def test_valid_small_job_renders(runner: Path, tmp_path: Path) -> None:
    # The positive twin of the tests below, so that they fail for the reason they claim.
    out = tmp_path / "out"
    job_path = write_job_file(small_job(out), out)
    completed = run([runner, "render", job_path, "--out", out, "--validation"])
    assert completed.returncode == 0, completed.describe()
    assert outputs_in(out) == ["homogeneous-box.exr", "homogeneous-box.png", "manifest.json"]


def test_invalid_json(runner: Path, tmp_path: Path) -> None:
    completed = render_job(runner, tmp_path, '{"version": 2, "images": [')
    assert_bad_input(completed)
    assert "json" in completed.stderr.lower(), completed.describe()


def test_unknown_key_names_json_path(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path)
    job["images"][0]["volume"]["densty"] = 1.0
    assert_bad_input(render_job(runner, tmp_path, job), "images[0].volume.densty")


def test_bad_value_names_json_path(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path)
    job["images"][0]["render"]["steps"] = 0
    assert_bad_input(render_job(runner, tmp_path, job), "images[0].render.steps")


def test_missing_shader_names_file(runner: Path, tmp_path: Path) -> None:
    missing = tmp_path / "no_such_shader.comp.glsl"
    job = small_job(tmp_path, source=str(missing))
    assert_bad_input(render_job(runner, tmp_path, job), "no_such_shader.comp.glsl")


def syntax_error_line() -> int:
    lines = (DATA / "syntax_error.comp.glsl").read_text().splitlines()
    (line,) = [n for n, text in enumerate(lines, start=1) if "SYNTAX ERROR HERE" in text]
    return line


def test_shader_syntax_error_names_file_and_line(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path, source=str(DATA / "syntax_error.comp.glsl"))
    completed = render_job(runner, tmp_path, job)
    assert_bad_input(completed, f"syntax_error.comp.glsl:{syntax_error_line()}")


def test_missing_include_names_it(runner: Path, tmp_path: Path) -> None:
    job = small_job(tmp_path, source=str(DATA / "missing_include.comp.glsl"))
    assert_bad_input(render_job(runner, tmp_path, job), "vkvol_no_such_header.glsl")


def test_second_image_failing_writes_nothing(runner: Path, tmp_path: Path) -> None:
    # Inputs are all checked before anything is written: a bad second image leaves no first.
    job = small_job(tmp_path)
    broken = json.loads(json.dumps(job["images"][0]))
    broken["name"] = "broken"
    broken["shader"]["source"] = str(DATA / "syntax_error.comp.glsl")
    job["images"].append(broken)
    completed = render_job(runner, tmp_path, job)
    assert_bad_input(completed, "syntax_error.comp.glsl")


@pytest.mark.parametrize("args", [[], ["render"], ["render", "job.json"]])
def test_usage_errors_exit_1(runner: Path, tmp_path: Path, args: list[str]) -> None:
    completed = run([runner, *args])
    assert completed.returncode == 1, completed.describe()
