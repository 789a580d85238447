"""`vkvol bake` and the assets `vkvol render` bakes, end to end: the smoke scene's voxels,
gradients, max grid and noise (a second bake rewrites nothing), the flame's profile and noise
(reused by a second render, another period baked beside them), and the errors named."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from support.images import read_exr
from support.paths import SCENES
from support.runner import assert_validation_clean, read_manifest, run_cli
from vkvol.bake import MANIFEST_NAME

SMOKE = SCENES / "smoke-texture.toml"
FLAME = SCENES / "flame.toml"


def snapshot(folder: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}


def test_cli_bake_of_the_smoke_scene(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "assets"
    done = run_cli("bake", SMOKE, "--out", out, "--noise", runner=runner)
    assert done.returncode == 0, done.describe()
    listing = json.loads((out / MANIFEST_NAME).read_text())
    assert list(listing["scenes"]) == [str(SMOKE.resolve())]
    manifest = listing["scenes"][str(SMOKE.resolve())]
    assert manifest["scene"] == str(SMOKE.resolve())
    kinds = [entry["kind"] for entry in manifest["assets"]]
    assert kinds == ["volume", "gradient", "maxgrid", "noise"]
    names = [entry["file"] for entry in manifest["assets"]]
    assert sorted(p.name for p in out.iterdir()) == sorted([*names, MANIFEST_NAME])
    for entry in manifest["assets"]:
        assert f"baked  {entry['kind']:<8} {out / entry['file']}" in done.stdout, done.stdout
    volume, gradient, grid, noise = manifest["assets"]
    assert volume["dims"] == gradient["dims"] == [64, 64, 64]
    assert (volume["channels"], gradient["channels"], grid["channels"]) == (1, 3, 1)
    assert grid["dims"] == [8, 8, 8]
    sizes = {e["kind"]: (out / e["file"]).stat().st_size for e in manifest["assets"]}
    assert sizes == {"volume": 64**3 * 4, "gradient": 64**3 * 12, "maxgrid": 8**3 * 4,
                     "noise": 64**3 * 4}  # fmt: skip
    # The max grid bounds the voxels of its blocks: 8^3 blocks of a 64^3 volume.
    voxels = np.fromfile(out / volume["file"], dtype="<f4").reshape(64, 64, 64)
    maxima = np.fromfile(out / grid["file"], dtype="<f4").reshape(8, 8, 8)
    assert np.all(voxels.reshape(8, 8, 8, 8, 8, 8).max(axis=(1, 3, 5)) <= maxima)

    before = snapshot(out)
    time.sleep(0.01)
    again = run_cli("bake", SMOKE, "--out", out, "--noise", runner=runner)
    assert again.returncode == 0, again.describe()
    assert again.stdout.count("cached ") == 4 and "baked" not in again.stdout, again.stdout
    assert "bake.json" in again.stdout and "(unchanged)" in again.stdout
    assert snapshot(out) == before, "the second bake rewrites nothing"


def test_the_readmes_two_bakes_into_one_folder_list_both_scenes(
    runner: Path, tmp_path: Path
) -> None:
    out = tmp_path / "bake"
    for scene in (SMOKE, FLAME):
        done = run_cli("bake", scene, "--out", out, runner=runner)
        assert done.returncode == 0, done.describe()
    scenes = json.loads((out / MANIFEST_NAME).read_text())["scenes"]
    assert list(scenes) == [str(SMOKE.resolve()), str(FLAME.resolve())]
    kinds = {key: [a["kind"] for a in entry["assets"]] for key, entry in scenes.items()}
    assert kinds == {
        str(SMOKE.resolve()): ["volume", "gradient", "maxgrid"],
        str(FLAME.resolve()): ["profile", "noise"],
    }
    listed = {a["file"] for entry in scenes.values() for a in entry["assets"]}
    assert {p.name for p in out.iterdir()} == {*listed, MANIFEST_NAME}


def test_cli_bake_errors(runner: Path, tmp_path: Path) -> None:
    bad_cells = run_cli("bake", SMOKE, "--out", tmp_path / "a", "--noise", "--noise-cells", "3")
    assert bad_cells.returncode == 2, bad_cells.describe()
    assert "divisor of 256" in bad_cells.stderr
    lonely = run_cli("bake", SMOKE, "--out", tmp_path / "a", "--noise-cells", "4")
    assert lonely.returncode == 2 and "--noise-cells is only for --noise" in lonely.stderr
    assert not (tmp_path / "a").exists()
    bad_scene = run_cli("bake", SMOKE, "--out", tmp_path / "b", "--set", "volume.density=-1")
    assert bad_scene.returncode == 2
    assert "volume.density = -1: must be >= 0 (from --set)" in bad_scene.stderr
    short = tmp_path / "short.raw"
    short.write_bytes(b"\0" * 10)
    done = run_cli(
        "bake", SMOKE, "--out", tmp_path / "c", "--set", f"volume.file={json.dumps(str(short))}",
        runner=runner,
    )  # fmt: skip
    assert done.returncode == 2, done.describe()
    assert f'volume.file = "{short}": ' in done.stderr and "is 10 bytes" in done.stderr
    assert [p.name for p in (tmp_path / "c").iterdir()] == [], "no partial asset is left"
    no_runner = run_cli("bake", SMOKE, "--out", tmp_path / "d", runner=tmp_path / "none")
    assert no_runner.returncode == 1, no_runner.describe()
    assert "volume.file: reading it needs the runner: the runner" in no_runner.stderr


def test_the_flames_assets_are_reused(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = run_cli("render", FLAME, "--out", out, "--validation", runner=runner)
    assert first.returncode == 0, first.describe()
    assets = out / "assets"
    before = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in assets.iterdir()}
    assert sorted(name.split("-")[0] for name in before) == ["bake.json", "noise", "profile"]
    image = read_exr(out / "flame.exr")

    second = run_cli("render", FLAME, "--out", out, "--validation", runner=runner)
    assert second.returncode == 0, second.describe()
    assert_validation_clean(read_manifest(out))
    after = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in assets.iterdir()}
    assert after == before, "nothing baked again, nothing rewritten"
    assert np.array_equal(read_exr(out / "flame.exr"), image)
    # Another period is another noise texture beside the first.
    third = run_cli("render", FLAME, "--out", out, "--set", "volume.noise_cells=2", runner=runner)
    assert third.returncode == 0, third.describe()
    noises = sorted(p.name for p in assets.glob("noise-*.raw"))
    assert len(noises) == 2 and set(before) < {p.name for p in assets.iterdir()}


def test_cli_bake_of_the_flame(runner: Path, tmp_path: Path) -> None:
    done = run_cli("bake", FLAME, "--out", tmp_path, runner=runner)
    assert done.returncode == 0, done.describe()
    lines = done.stdout.splitlines()
    assert lines[0].startswith("vkvol: baked  profile  ") and lines[0].endswith(".exr")
    assert lines[1].startswith("vkvol: baked  noise    ") and lines[1].endswith(".raw")
    again = run_cli("bake", FLAME, "--out", tmp_path, runner=runner)
    assert [line.split()[1] for line in again.stdout.splitlines()[:2]] == ["cached", "cached"]
    assert "(unchanged)" in again.stdout
