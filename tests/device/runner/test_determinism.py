"""The same job gives the same bytes: rendered again, and on one thread instead of many
(lavapipe's LP_NUM_THREADS), with jitter on."""

from __future__ import annotations

from pathlib import Path

from support.paths import SCENES
from support.runner import checked_render, render_scene, run_runner


def test_the_same_job_gives_identical_bytes(runner: Path, tmp_path: Path) -> None:
    sets = ["image.width=96", "image.height=96", "render.jitter=true"]
    render_scene(
        SCENES / "fireball.toml", tmp_path / "first", *sets, validation=False, runner=runner
    )
    job = tmp_path / "first" / "job.json"
    for name, env in (("again", None), ("one-thread", {"LP_NUM_THREADS": "1"})):
        done = run_runner("render", job, "--out", tmp_path / name, env=env, runner=runner)
        checked_render(done, tmp_path / name, validation=False)
    for name in ("fireball.exr", "fireball.png"):
        reference = (tmp_path / "first" / name).read_bytes()
        assert (tmp_path / "again" / name).read_bytes() == reference
        assert (tmp_path / "one-thread" / name).read_bytes() == reference
