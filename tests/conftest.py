"""Shared fixtures. Nothing is skipped: without a built runner the end-to-end tests fail."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from support import (
    REPO_ROOT,
    Completed,
    assert_validation_clean,
    load_manifest,
    read_exr,
    run_cli,
    runner_path,
)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def runner() -> Path:
    path = runner_path()
    if not path.is_file():
        pytest.fail(f"the runner {path} does not exist: run `make` first (or set VKVOL_RUNNER)")
    return path


@dataclass
class Rendered:
    out_dir: Path
    completed: Completed
    manifest: dict[str, Any]

    def image(self, index: int = 0) -> dict[str, Any]:
        return self.manifest["images"][index]

    def path(self, key: str, index: int = 0) -> Path:
        """An output named by the manifest ("exr" or "png"), absolute or relative to DIR."""
        where = Path(self.image(index)[key])
        return where if where.is_absolute() else self.out_dir / where

    def pixels(self, index: int = 0) -> npt.NDArray[np.float32]:
        return read_exr(self.path("exr", index))


RenderScene = Callable[..., Rendered]


@pytest.fixture
def render_scene(runner: Path, tmp_path: Path) -> RenderScene:
    """Render a scene through the `vkvol` CLI with --validation; asserts success and no messages."""
    count = 0

    def render(scene: Path, *overrides: str) -> Rendered:
        nonlocal count
        count += 1
        out_dir = tmp_path / f"render{count}"
        sets = [arg for value in overrides for arg in ("--set", value)]
        completed = run_cli("render", scene, "--out", out_dir, "--validation", *sets, runner=runner)
        assert completed.returncode == 0, completed.describe()
        manifest = load_manifest(out_dir)
        assert_validation_clean(manifest)
        return Rendered(out_dir, completed, manifest)

    return render
