"""`vkvol render` when something is wrong, end to end: a bad scene is exit 2 before the runner
starts, naming the file and key; a runner failure passes its exit code and stderr through, with
the files the user wrote named rather than their copies staged into the job's folder (a broken
marcher of VKVOL_ROOT, a user function with a compile error, in its own file or in a file it
includes); and nothing is left behind."""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

from support.images import outputs_in
from support.jobs import job_dict
from support.paths import DATA, REPO_ROOT, SCENES
from support.runner import Completed, run, run_cli, run_runner, write_job_file
from vkvol.scene import load_scene

EXIT_BAD_INPUT = 2
USER_SCENE = SCENES / "user-volume.toml"
SMOKE = SCENES / "smoke-texture.toml"


def syntax_error_line() -> int:
    lines = (DATA / "syntax_error.comp.glsl").read_text().splitlines()
    (line,) = [n for n, text in enumerate(lines, start=1) if "SYNTAX ERROR HERE" in text]
    return line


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
    # Named as the checkout's file, not as the copy staged into the job's folder.
    march = root / "shaders" / "techniques" / "march.comp.glsl"
    assert f"{march}:{syntax_error_line()}" in completed.stderr, completed.describe()
    assert "inputs/shaders-" not in completed.stderr, completed.describe()
    assert "vkvol-runner: error:" in completed.stderr
    assert f"vkvol: error: vkvol-runner failed with exit code {EXIT_BAD_INPUT}" in completed.stderr
    assert outputs_in(out) == []


def test_bad_device_exit_code_passes_through(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    args = ["--validation", "--device", "no-such-device-anywhere"]
    scene = load_scene(SCENES / "homogeneous-box.toml")
    job_path = write_job_file(job_dict(scene, "box", tmp_path / "direct"), tmp_path / "direct")
    direct = run_runner("render", job_path, "--out", tmp_path / "direct" / "out", *args,
                        runner=runner)  # fmt: skip
    assert direct.returncode not in (0, 1, 2), direct.describe()
    completed = run_cli("render", SCENES / "homogeneous-box.toml", "--out", out, *args,
                        runner=runner)  # fmt: skip
    assert completed.returncode == direct.returncode, completed.describe()
    assert direct.stderr.strip() in completed.stderr
    assert outputs_in(out) == []


def test_user_volume_compile_error_names_its_file_and_line(runner: Path, tmp_path: Path) -> None:
    source = DATA / "user_volume_error.glsl"
    lines = source.read_text().splitlines()
    (line,) = [n for n, text in enumerate(lines, start=1) if "ERROR HERE" in text]
    assert line == 4
    text = USER_SCENE.read_text()
    old = 'source = "user/soft_sphere.glsl"'
    assert old in text
    scene = tmp_path / "broken-user.toml"
    scene.write_text(text.replace(old, f"source = {json.dumps(str(source.resolve()))}"))
    out = tmp_path / "out"
    completed = run_cli("render", scene, "--out", out, "--validation", runner=runner)
    assert completed.returncode == EXIT_BAD_INPUT, completed.describe()
    assert f"{source.resolve()}:{line}" in completed.stderr, completed.describe()
    assert "inputs/user-" not in completed.stderr, "the user's file, not its staged copy"
    assert "vkvol-runner: error:" in completed.stderr, completed.describe()
    assert outputs_in(out) == [], f"a failed render left {outputs_in(out)}"


def user_scene(folder: Path, source: Path) -> Path:
    text = USER_SCENE.read_text()
    old = 'source = "user/soft_sphere.glsl"'
    assert old in text
    scene = folder / "user.toml"
    scene.write_text(text.replace(old, f"source = {json.dumps(str(source))}"))
    return scene


def test_an_error_in_a_file_the_user_function_includes_names_that_file(
    runner: Path, tmp_path: Path
) -> None:
    """The error is in fx/lib/shape.glsl, which fx/ball.glsl includes: the message names the
    user's own lib/shape.glsl and its line, not the copy under inputs/user-HASH/."""
    (tmp_path / "fx" / "lib").mkdir(parents=True)
    ball = tmp_path / "fx" / "ball.glsl"
    ball.write_text(
        '#include "lib/shape.glsl"\n'
        "VolumeSample vkvol_volume(vec3 position) {\n"
        "  return VolumeSample(pc.density * shape(position), pc.color);\n"
        "}\n"
    )
    shape = tmp_path / "fx" / "lib" / "shape.glsl"
    shape.write_text("float shape(vec3 p) {\n  return no_such_function(p);  // line 2\n}\n")
    out = tmp_path / "out"
    completed = run_cli("render", user_scene(tmp_path, ball), "--out", out, runner=runner)
    assert completed.returncode == EXIT_BAD_INPUT, completed.describe()
    assert f"{shape}:2" in completed.stderr, completed.describe()
    assert "inputs/user-" not in completed.stderr, completed.describe()
    assert outputs_in(out) == []


def test_a_text_file_named_vdb_is_not_an_openvdb_file_before_the_runner_renders(
    runner: Path, volume_files: Path, tmp_path: Path
) -> None:
    scene = tmp_path / "broken.toml"
    scene.write_text(
        SMOKE.read_text()
        .replace('"data/smoke64.raw"', json.dumps(str(volume_files / "broken.vdb")))
        .replace("dims = [64, 64, 64]\n", "")
        .replace('type = "u8"\n', "")
        .replace("bounds = [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]\n", "")
    )
    done = run_cli("render", scene, "--out", tmp_path / "out", runner=runner)
    assert done.returncode == 2, done.describe()
    assert done.stderr == (
        f'vkvol: error: {scene}: volume.file = "{volume_files / "broken.vdb"}": not an OpenVDB '
        "file (it does not begin with OpenVDB's magic number, 20 42 44 56 00 00 00 00)\n"
    )
    assert not (tmp_path / "out").exists(), "nothing is written for a bad scene"


def test_an_assets_folder_that_cannot_be_written_is_named(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "assets").write_text("a file, not a folder")
    done = run_cli("render", SCENES / "flame.toml", "--out", out, runner=runner)
    assert done.returncode == 1, done.describe()
    assert done.stderr.startswith(f"vkvol: error: cannot bake the assets into {out / 'assets'}: ")
    assert not (out / "job.json").exists()
