"""`vkvol-runner volume-info`, through which the pipeline reads volume files: an OpenVDB grid's
dims and world bounds (which a job without `bounds` takes), a TIFF stack's dims, and every bad
file named (a short .raw, one without dims, a 2D image, another suffix, a broken VDB); a file's
bounds asked of the runner once, until the file changes."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import tifffile
from support.jobs import job_dict
from support.paths import REPO_ROOT
from support.runner import run_runner
from support.scenes import ORIGIN, texture_raw
from vkvol.job.build import build_job
from vkvol.job.stage import Stager
from vkvol.runner.volume_files import texture_bounds, volume_info
from vkvol.scene import SceneError, parse_scene


def test_an_openvdb_grid_is_described(runner: Path, volume_files: Path) -> None:
    info = run_runner("volume-info", volume_files / "v.vdb", runner=runner)
    assert info.returncode == 0, info.describe()
    described = json.loads(info.stdout)
    assert described["description"] == "openvdb grid density"
    lo, hi = (np.array(corner) for corner in described["world_bounds"])
    # The fog sphere of radius 0.8 on 16 voxels across [-1, 1]: bounds cover it, whole voxels.
    assert np.all(lo < -0.8) and np.all(hi > 0.8)
    np.testing.assert_allclose((hi - lo) / described["dims"], 2.0 / 16)
    assert volume_info(volume_files / "v.vdb", runner=runner)["dims"] == described["dims"]


def test_a_tiff_stack_has_its_dims(runner: Path, tmp_path: Path) -> None:
    stack = tmp_path / "constant.tif"
    tifffile.imwrite(stack, np.ones((3, 4, 5), dtype=np.float32), photometric="minisblack")
    info = run_runner("volume-info", stack, runner=runner)
    assert info.returncode == 0, info.describe()
    assert json.loads(info.stdout)["dims"] == [5, 4, 3]


def test_bad_volume_files_are_named(runner: Path, tmp_path: Path) -> None:
    raw = tmp_path / "short.raw"
    raw.write_bytes(b"\0" * 10)
    bad_size = run_runner("volume-info", raw, "--dims", 2, 2, 2, "--type", "u16", runner=runner)
    assert bad_size.returncode == 2, bad_size.describe()
    assert "short.raw: is 10 bytes, but 2x2x2 voxels of 2 bytes need 16" in bad_size.stderr
    no_dims = run_runner("volume-info", raw, runner=runner)
    assert no_dims.returncode == 2, no_dims.describe()
    assert "textures.volume.dims: missing" in no_dims.stderr
    flat = tmp_path / "flat.tif"
    tifffile.imwrite(flat, np.ones((4, 4), dtype=np.float32))
    not_3d = run_runner("volume-info", flat, runner=runner)
    assert not_3d.returncode == 2, not_3d.describe()
    assert "flat.tif: is a 2D image, not a volume" in not_3d.stderr
    text = tmp_path / "notes.txt"
    text.write_text("not a volume")
    wrong_kind = run_runner("volume-info", text, runner=runner)
    assert wrong_kind.returncode == 2, wrong_kind.describe()
    assert "expected a .raw, .vdb, .tif or .tiff file, got notes.txt" in wrong_kind.stderr


def test_a_job_takes_an_openvdb_files_bounds_from_the_runner(
    runner: Path, volume_files: Path, tmp_path: Path
) -> None:
    info = run_runner("volume-info", volume_files / "v.vdb", runner=runner)
    expected = json.loads(info.stdout)["world_bounds"]
    scene = parse_scene(texture_raw("v.vdb"), ORIGIN, base_dir=volume_files)
    (image,) = job_dict(scene, "t", tmp_path, root=REPO_ROOT, runner=runner)["images"]
    assert [image["volume"]["bounds_min"], image["volume"]["bounds_max"]] == expected
    assert "bounds" not in image["metadata"]["volume"], "metadata is the scene as written"


def test_an_unreadable_vdb_names_volume_file(
    runner: Path, volume_files: Path, tmp_path: Path
) -> None:
    scene = parse_scene(texture_raw("magic-only.vdb"), ORIGIN, base_dir=volume_files)
    with pytest.raises(SceneError) as caught:
        build_job(scene, "t", Stager(tmp_path), root=REPO_ROOT, origin=ORIGIN, runner=runner)
    (line,) = caught.value.problems
    path = (volume_files / "magic-only.vdb").resolve()
    assert line.startswith(f'{ORIGIN}: volume.file = "{path}": cannot read its world bounds: ')
    assert "magic-only.vdb" in line.split("world bounds: ")[1], line


def test_a_files_bounds_are_asked_of_the_runner_once_until_it_changes(
    runner: Path, volume_files: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("VKVOL_CACHE_DIR", str(tmp_path / "cache"))
    grid = tmp_path / "v.vdb"
    shutil.copy2(volume_files / "v.vdb", grid)
    scene = parse_scene(texture_raw("v.vdb"), ORIGIN, base_dir=tmp_path)
    truth = texture_bounds(scene.volume, runner=runner)
    (kept,) = (tmp_path / "cache" / "volume-info").iterdir()
    assert json.loads(kept.read_text())["world_bounds"] == truth
    # What is kept is what a second call answers, without the runner...
    planted = json.loads(kept.read_text())
    planted["world_bounds"] = [[-5.0, -5.0, -5.0], [5.0, 5.0, 5.0]]
    kept.write_text(json.dumps(planted))
    assert texture_bounds(scene.volume, runner=runner) == planted["world_bounds"]
    # ...until the file changes: then the runner is asked again.
    stamp = grid.stat().st_mtime_ns + 1_000_000_000
    os.utime(grid, ns=(stamp, stamp))
    assert texture_bounds(scene.volume, runner=runner) == truth
    # A damaged entry is asked again too.
    for entry in (tmp_path / "cache" / "volume-info").iterdir():
        entry.write_text("{not json")
    assert texture_bounds(scene.volume, runner=runner) == truth
