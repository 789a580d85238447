"""A user volume function of the wrong shape, end to end: `vkvol render` exits 2 with one error
that names the user's own file (and line, where there is one), the signature the file must
define and where it is documented, and no error in vkvol's own shaders (march.glsl calls the
function; what glslang reports there only follows from the user's mistake)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from support.images import outputs_in
from support.paths import SCENES
from support.runner import Completed, run_cli

EXIT_BAD_INPUT = 2
EXPECTED = "VolumeSample vkvol_volume(vec3 position)"
VKVOL_FILES = ("march.glsl", "volume.glsl", "march.comp.glsl")

RIGHT = """\
VolumeSample vkvol_volume(vec3 position) {
  return VolumeSample(pc.density, pc.color);
}
"""

# name: (the user's file, the line the error names or None for the whole file, what the
# message says of it)
MISTAKES = {
    "returns-float": (
        "// A soft sphere that forgot the emission.\n"
        "float vkvol_volume(vec3 position) {\n"
        "  return pc.density;\n"
        "}\n",
        2,
        "defines float vkvol_volume(vec3 position)",
    ),
    "vec2-parameter": (
        "VolumeSample vkvol_volume(vec2 position) {\n"
        "  return VolumeSample(pc.density * length(position), pc.color);\n"
        "}\n",
        1,
        "defines VolumeSample vkvol_volume(vec2 position)",
    ),
    # The body fails too, and the user's own error stays beside the signature's.
    "vec2-parameter-used-as-vec3": (
        "VolumeSample vkvol_volume(vec2 position) {\n"
        "  vec3 offset = position - 0.5 * (pc.bounds_min + pc.bounds_max);\n"
        "  return VolumeSample(pc.density * length(offset), pc.color);\n"
        "}\n",
        1,
        "defines VolumeSample vkvol_volume(vec2 position)",
    ),
    "no-parameter": (
        "VolumeSample vkvol_volume() {\n  return VolumeSample(pc.density, pc.color);\n}\n",
        1,
        "defines VolumeSample vkvol_volume()",
    ),
    "out-parameter": (
        "VolumeSample vkvol_volume(out vec3 position) {\n"
        "  position = vec3(0.0);\n"
        "  return VolumeSample(pc.density, pc.color);\n"
        "}\n",
        1,
        "defines VolumeSample vkvol_volume(out vec3 position)",
    ),
    "other-name": (
        "\nVolumeSample soft_sphere(vec3 position) {\n"
        "  return VolumeSample(pc.density, pc.color);\n"
        "}\n",
        2,
        "defines VolumeSample soft_sphere(vec3 position)",
    ),
    "declared-only": (
        "VolumeSample vkvol_volume(vec3 position);\n",
        None,
        f"does not define {EXPECTED}",
    ),
    "defined-twice": (RIGHT + "\n" + RIGHT, 5, "'vkvol_volume' : function already has a body"),
    "own-main": (RIGHT + "\nvoid main() {}\n", 5, "defines main()"),
}


def user_scene(folder: Path, source: Path) -> Path:
    text = (SCENES / "user-volume.toml").read_text(encoding="utf-8")
    old = 'source = "user/soft_sphere.glsl"'
    assert old in text
    text = text.replace(old, f"source = {json.dumps(str(source))}")
    scene = folder / "user.toml"
    scene.write_text(text, encoding="utf-8")
    return scene


def render_user_function(
    runner: Path, folder: Path, glsl: str, technique: str = "compute"
) -> tuple[Path, Completed]:
    source = folder / "volume_function.glsl"
    source.write_text(glsl, encoding="utf-8")
    out = folder / "out"
    # A cache of its own: a module compiled before the contract was checked is not reused.
    env = {**os.environ, "VKVOL_CACHE_DIR": str(folder / "cache")}
    completed = run_cli(
        "render", user_scene(folder, source), "--out", out,
        "--set", "image.width=8", "--set", "image.height=8",
        "--set", f'render.technique="{technique}"', runner=runner, env=env,
    )  # fmt: skip
    assert outputs_in(out) == [], f"a failed render left {outputs_in(out)}"
    return source, completed


def assert_names_the_users_file(source: Path, line: int | None, says: str, done: Completed) -> None:
    assert done.returncode == EXIT_BAD_INPUT, done.describe()
    place = f"{source}:{line}: " if line is not None else f"{source}: "
    assert f"shader compile failed: {place}{says}" in done.stderr, done.describe()
    assert EXPECTED in done.stderr, done.describe()
    assert "docs/job-format.md" in done.stderr, done.describe()
    assert "inputs/user-" not in done.stderr, "the user's file, not its staged copy"
    for vkvol_file in VKVOL_FILES:
        assert vkvol_file not in done.stderr, done.describe()


@pytest.mark.parametrize("mistake", list(MISTAKES))
def test_a_signature_mistake_names_the_users_file(
    runner: Path, tmp_path: Path, mistake: str
) -> None:
    glsl, line, says = MISTAKES[mistake]
    source, done = render_user_function(runner, tmp_path, glsl)
    assert_names_the_users_file(source, line, says, done)


def test_the_users_own_errors_stay_beside_the_signatures(runner: Path, tmp_path: Path) -> None:
    glsl, _, _ = MISTAKES["vec2-parameter-used-as-vec3"]
    source, done = render_user_function(runner, tmp_path, glsl)
    assert f"{source}:2: '-' :  wrong operand types" in done.stderr, done.describe()
    assert "further error in vkvol's shaders follows from these" in done.stderr, done.describe()


@pytest.mark.parametrize("technique", ["fragment", "slices"])
def test_the_raster_techniques_name_the_users_file_too(
    runner: Path, tmp_path: Path, technique: str
) -> None:
    glsl, line, says = MISTAKES["returns-float"]
    source, done = render_user_function(runner, tmp_path, glsl, technique)
    assert_names_the_users_file(source, line, says, done)
