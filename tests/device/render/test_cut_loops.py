"""Loops cut by the driver are detected, not estimated: lavapipe ends an invocation's loops after
65,535 back-edges in all and the invocation then writes a plausible, wrong pixel. Every
invocation checks at its end whether that happened (shaders/include/stats.glsl); the runner then
fails the image alone, with exit code 5 and a message that says so: no EXR or PNG of it, and the
manifest lists it under `failed`."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.images import outputs_in
from support.paths import SCENES
from support.runner import RenderScene, read_manifest, run_cli

EXIT_CUT = 5

# A user function whose every sample runs a loop of params[1] turns (adding 1e-12 to the soft
# sphere's extinction each turn): at 128 steps and 1000 turns a ray takes 128,000 iterations.
LOOPY = """\
VolumeSample vkvol_volume(vec3 position) {
  float extra = 0.0;
  for (uint i = 0u; i < uint(frame.user_params[0].y); ++i) extra += 1e-12;
  vec3 offset = position - 0.5 * (pc.bounds_min + pc.bounds_max);
  return VolumeSample(pc.density * exp(-dot(offset, offset) / (2.0 * 0.35 * 0.35)) + extra,
                      pc.color);
}
"""


def loopy_scene(folder: Path, turns: int) -> Path:
    (folder / "loopy.glsl").write_text(LOOPY, encoding="utf-8")
    text = (SCENES / "user-volume.toml").read_text(encoding="utf-8")
    text = text.replace('source = "user/soft_sphere.glsl"', f'source = "{folder / "loopy.glsl"}"')
    text = text.replace("params = [0.35]", f"params = [0.35, {turns}.0]")
    scene = folder / "loopy.toml"
    scene.write_text(text, encoding="utf-8")
    return scene


SMALL = ["--set", "image.width=16", "--set", "image.height=16"]


@pytest.mark.parametrize(
    ("technique", "steps", "turns"),
    [("compute", 128, 1000), ("fragment", 128, 1000), ("slices", 8, 70000)],
)
def test_a_user_functions_loops_cut_short_fail_the_image(
    runner: Path, tmp_path: Path, technique: str, steps: int, turns: int
) -> None:
    """The estimate cannot see a user function's loops: the check at the end of every
    invocation does, for each technique."""
    out = tmp_path / "out"
    done = run_cli(
        "render", loopy_scene(tmp_path, turns), "--out", out, *SMALL,
        "--set", f"render.technique={technique!r}".replace("'", '"'),
        "--set", f"render.steps={steps}", runner=runner,
    )  # fmt: skip
    assert done.returncode == EXIT_CUT, done.describe()
    assert "the driver cut the loops of" in done.stderr, done.stderr
    assert "the image is not what the shader computes" in done.stderr
    assert "exit code 5 (the driver cut the shader's loops short)" in done.stderr
    assert outputs_in(out) == ["manifest.json"], "no image of a cut render"
    manifest = read_manifest(out)
    assert manifest.images == []
    (failed,) = manifest.failed
    assert (failed.name, failed.kind) == ("loopy", "cut")
    assert "the driver cut the loops of" in failed.message


def test_the_same_function_within_the_budget_renders_its_true_value(
    render_scene: RenderScene, tmp_path: Path
) -> None:
    """One turn per sample: nothing is cut, and the centre is the sphere's opacity (0.969; cut,
    it was 0.845)."""
    rendered = render_scene(loopy_scene(tmp_path, 1), "image.width=17", "image.height=17")
    assert rendered.pixels()[8, 8, 3] == pytest.approx(0.9687, abs=2e-3)


def test_a_fireball_past_the_estimate_is_caught(runner: Path, tmp_path: Path) -> None:
    """12,000 steps pass the estimate (about 4.25 iterations per step assumed, 6.5-7 taken) but
    not the driver: the image fails instead of differing from the converged one."""
    done = run_cli(
        "render", SCENES / "fireball.toml", "--out", tmp_path / "out", *SMALL,
        "--set", "render.steps=12000", runner=runner,
    )  # fmt: skip
    assert done.returncode == EXIT_CUT, done.describe()
    assert "the driver cut the loops of" in done.stderr
