"""lavapipe ends a shader invocation's loops after 65,535 iterations (the stability suite found
it): the marcher's loops are unrolled to stay under it, so a 200,000-step march is exact, and a
job whose loops would still pass it is refused before it renders, naming the keys that count."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from support.oracle import chord_length, scene_rays
from support.paths import SCENES
from support.runner import RenderScene, run_cli
from vkvol.scene import load_scene


def test_a_long_march_is_exact_on_lavapipe(render_scene: RenderScene) -> None:
    """200,000 steps: more than lavapipe's 65,535 loop iterations, fine once unrolled by 4."""
    sets = ["render.steps=200000", "image.width=24", "image.height=16"]
    rendered = render_scene(SCENES / "homogeneous-box.toml", *sets)
    scene = load_scene(SCENES / "homogeneous-box.toml", sets)
    eye, directions = scene_rays(scene)
    length = chord_length(eye, directions, *scene.volume.bounds)
    assert (length > 0).sum() > 50
    rgb = np.exp(-scene.volume.density * length)[..., None] * np.array(scene.render.background[:3])
    got = rendered.pixels()
    assert np.max(np.abs(got[..., :3] - rgb) / rgb) < 1e-5
    assert rendered.entry().samples > 200000 * 10


def test_a_job_beyond_the_loop_budget_is_refused(runner: Path, tmp_path: Path) -> None:
    done = run_cli(
        "render", SCENES / "fireball.toml", "--out", tmp_path / "out",
        "--set", "render.steps=512", "--set", "lighting.direction=[0, 1, 0]",
        "--set", "lighting.shadow_steps=64", runner=runner,
    )  # fmt: skip
    assert done.returncode == 5, done.describe()  # the exit code of an image cut short
    assert "lavapipe ends a shader invocation's loops after 65535 iterations" in done.stderr
    assert "render.steps 512, lighting.shadow_steps 64, volume.octaves 4" in done.stderr
    assert not list((tmp_path / "out").glob("*.exr"))
