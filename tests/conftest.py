"""The fixtures every test folder shares, built on support.runner. Nothing is skipped: without a
built runner the tests that need it fail, saying how to build it."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tifffile
from support import runner as runs
from support.runner import Render, RenderJob, RenderScene, runner_path
from support.service import Postgres
from support.volumes import write_fog_sphere_vdb
from vkvol.job.model import Job


@pytest.fixture(scope="session")
def postgres() -> Iterator[Postgres]:
    """A throwaway PostgreSQL cluster for the session (its databases made by the tests)."""
    cluster = Postgres()
    try:
        yield cluster
    finally:
        cluster.stop()


@pytest.fixture(scope="session")
def runner() -> Path:
    path = runner_path()
    if not path.is_file():
        pytest.fail(f"the runner {path} does not exist: run `make` first (or set VKVOL_RUNNER)")
    return path


@pytest.fixture
def render_scene(runner: Path, tmp_path: Path) -> RenderScene:
    """`render_scene(SCENE, "key=value", ...)`: `vkvol render` with --validation into a fresh
    folder; asserts success, a manifest that reads as the model and no validation message."""
    count = 0

    def render(scene: Path, *overrides: str, validation: bool = True) -> Render:
        nonlocal count
        count += 1
        out_dir = tmp_path / f"render{count}"
        return runs.render_scene(scene, out_dir, *overrides, validation=validation, runner=runner)

    return render


@pytest.fixture
def render_job(runner: Path, tmp_path: Path) -> RenderJob:
    """`render_job(job, *runner_args)`: the job (a model or its JSON) rendered by the runner
    with --validation in a fresh folder; asserts success and checks the events and manifest."""
    count = 0

    def render(job: Job | dict[str, Any], *args: str, **options: Any) -> Render:
        nonlocal count
        count += 1
        return runs.render_job(job, tmp_path / f"job{count}", *args, runner=runner, **options)

    return render


@pytest.fixture(scope="session")
def volume_files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with a small volume of every kind the runner reads: v.raw (4 x 3 x 2 u8), v.tif,
    v.vdb (an OpenVDB fog sphere written by OpenVDB's own bindings), and for the errors
    broken.vdb (a text file), magic-only.vdb (OpenVDB's magic number and nothing else, which
    the schema lets through and the runner cannot read) and folder.raw (a folder)."""
    folder = tmp_path_factory.mktemp("volumes")
    np.arange(4 * 3 * 2, dtype=np.uint8).tofile(folder / "v.raw")
    tifffile.imwrite(folder / "v.tif", np.ones((2, 3, 4), np.float32), photometric="minisblack")
    write_fog_sphere_vdb(folder / "v.vdb", 16, 0.8)
    (folder / "broken.vdb").write_bytes(b"not an OpenVDB file")
    (folder / "magic-only.vdb").write_bytes(b" BDV\0\0\0\0")
    (folder / "folder.raw").mkdir()
    return folder
