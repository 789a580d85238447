"""The same job gives the same bytes, on one thread or many (lavapipe's LP_NUM_THREADS)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from support import SCENES, run_cli


def render(runner: Path, out: Path, threads: str | None = None) -> None:
    env = dict(os.environ)
    if threads is not None:
        env["LP_NUM_THREADS"] = threads
    done = subprocess.run(
        [str(runner), "render", str(out.parent / "first" / "job.json"), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert done.returncode == 0, done.stderr


def test_the_same_job_gives_identical_bytes(runner: Path, tmp_path: Path) -> None:
    sets = ["--set", "image.width=96", "--set", "image.height=96", "--set", "render.jitter=true"]
    first = run_cli(
        "render", SCENES / "fireball.toml", "--out", tmp_path / "first", *sets, runner=runner
    )
    assert first.returncode == 0, first.describe()
    render(runner, tmp_path / "again")
    render(runner, tmp_path / "one-thread", threads="1")
    for name in ("fireball.exr", "fireball.png"):
        reference = (tmp_path / "first" / name).read_bytes()
        assert (tmp_path / "again" / name).read_bytes() == reference
        assert (tmp_path / "one-thread" / name).read_bytes() == reference
