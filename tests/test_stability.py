"""`vkvol stability`: the shaders' hard cases on the device (`vkvol-runner probe`) against fp64
references, the report it writes, and lavapipe's loop budget that the suites found."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from conftest import RenderScene
from support import SCENES, run_cli
from test_homogeneous_box import reference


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


def test_a_long_march_is_exact_on_lavapipe(render_scene: RenderScene) -> None:
    """200,000 steps: more than lavapipe's 65,535 loop iterations, fine once unrolled by 4."""
    rendered = render_scene(
        SCENES / "homogeneous-box.toml", "render.steps=200000", "image.width=24", "image.height=16"
    )
    expected, _, _ = reference(rendered.manifest["images"][0]["metadata"])
    got = rendered.pixels()
    rgb = expected[..., :3]
    assert np.max(np.abs(got[..., :3] - rgb) / rgb) < 1e-5
    assert rendered.image()["samples"] > 200000 * 10


def test_a_job_beyond_the_loop_budget_is_refused(runner: Path, tmp_path: Path) -> None:
    done = run_cli(
        "render",
        SCENES / "fireball.toml",
        "--out",
        tmp_path / "out",
        "--set",
        "render.steps=512",
        "--set",
        "lighting.direction=[0, 1, 0]",
        "--set",
        "lighting.shadow_steps=64",
        runner=runner,
    )
    assert done.returncode == 3
    assert "lavapipe ends a shader invocation's loops after 65535 iterations" in done.stderr
    assert "render.steps 512, lighting.shadow_steps 64, volume.octaves 4" in done.stderr
    assert not list((tmp_path / "out").glob("*.exr"))
