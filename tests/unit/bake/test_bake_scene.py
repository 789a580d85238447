"""`bake_scene` for the scenes whose assets need no runner: the ramps of the fireball and the
explosion, the flame's profile and noise, noise on request; content addressing (same inputs,
same names, nothing rewritten) and the canonical digest."""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.images import read_exr
from support.luts import lut_of
from support.paths import SCENES
from support.scenes import explosion_raw, flame_raw
from vkvol.bake import (
    BakeError,
    asset_digest,
    asset_file_name,
    bake_scene,
    flame_assets,
    flame_profile,
    noise_texture,
)
from vkvol.scene import (
    DEFAULT_FLAME_GRADIENT,
    Explosion,
    load_scene,
    parse_scene,
)


def snapshot(folder: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}


def test_fireball_bakes_its_gradient_ramp(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "fireball.toml")
    result = bake_scene(scene, tmp_path)
    (asset,) = result.assets
    assert asset.kind == "ramp" and asset.entry["from"]["key"] == "volume.gradient"
    data = np.fromfile(tmp_path / asset.file, dtype="<f4").reshape(256, 4)
    np.testing.assert_array_equal(data, lut_of(scene.volume.gradient).astype(np.float32))


def test_noise_only_when_asked(tmp_path: Path) -> None:
    box = load_scene(SCENES / "homogeneous-box.toml")
    nothing = bake_scene(box, tmp_path / "a")
    assert nothing.assets == [] and nothing.manifest["assets"] == []
    eight = bake_scene(box, tmp_path / "b", noise=True)
    (noise,) = eight.assets
    assert noise.kind == "noise" and noise.entry["dims"] == [64, 64, 64]
    assert noise.entry["from"]["cells"] == 8
    data = np.fromfile(tmp_path / "b" / noise.file, dtype="<f4").reshape(64, 64, 64)
    np.testing.assert_array_equal(data, noise_texture())
    four = bake_scene(box, tmp_path / "b", noise=True, noise_cells=4)
    assert four.assets[0].file != noise.file, "another period, another name"
    with pytest.raises(BakeError):
        bake_scene(box, tmp_path / "c", noise=True, noise_cells=6)
    assert not (tmp_path / "c").exists()


def test_digest_is_canonical() -> None:
    a = asset_digest("ramp", {"stops": [[0, 1, 1, 1, 1]], "size": 256})
    assert a == asset_digest("ramp", {"size": 256, "stops": [[0, 1, 1, 1, 1]]})
    assert a != asset_digest("ramp", {"stops": [[0, 1, 1, 1, 1]], "size": 128})
    assert a != asset_digest("noise", {"stops": [[0, 1, 1, 1, 1]], "size": 256})
    assert re.fullmatch(r"[0-9a-f]{64}", a)
    assert asset_file_name("ramp", a) == f"ramp-{a[:16]}.raw"


def test_the_flame_bake_is_content_addressed(tmp_path: Path) -> None:
    scene = parse_scene(flame_raw())
    first = bake_scene(scene, tmp_path / "a")
    assert [a.kind for a in first.assets] == ["profile", "noise"]
    assert [a.cached for a in first.assets] == [False, False]
    profile, noise = first.assets
    assert profile.file.startswith("profile-") and profile.file.endswith(".exr")
    assert len(profile.file) == len("profile-") + 16 + len(".exr")
    assert noise.entry["from"]["cells"] == 8
    stored = read_exr(tmp_path / "a" / profile.file)
    np.testing.assert_array_equal(stored, flame_profile(DEFAULT_FLAME_GRADIENT, aspect=2.0))
    times = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "a").iterdir()}

    again = bake_scene(scene, tmp_path / "a")
    assert [a.cached for a in again.assets] == [True, True]
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "a").iterdir()} == times
    elsewhere = bake_scene(scene, tmp_path / "b")
    assert [a.file for a in elsewhere.assets] == [a.file for a in first.assets], "same names"

    def names(**changes: Any) -> list[str]:
        raw = flame_raw(**changes)
        return [a.file for a in bake_scene(parse_scene(raw), tmp_path / "c").assets]

    base = [a.file for a in first.assets]
    stops = copy.deepcopy(DEFAULT_FLAME_GRADIENT)
    stops[0][1] = 5.0
    changed = names(gradient=stops)
    assert changed[0] != base[0] and changed[1] == base[1], "another ramp, another profile"
    changed = names(bounds=[[-1, -1, -1], [1, 1, 1]])
    assert changed[0] != base[0] and changed[1] == base[1], "another aspect, another profile"
    changed = names(noise_cells=4)
    assert changed[0] == base[0] and changed[1] != base[1], "another period, another noise"
    # Neither the density nor the time change an asset.
    assert names(density=3, time=5, noise_amp=0.4) == base


def test_bake_with_noise_lists_the_flames_noise_once(tmp_path: Path) -> None:
    result = bake_scene(parse_scene(flame_raw()), tmp_path, noise=True)
    assert [a.kind for a in result.assets] == ["profile", "noise"]
    result = bake_scene(parse_scene(flame_raw()), tmp_path, noise=True, noise_cells=4)
    assert [a.kind for a in result.assets] == ["profile", "noise", "noise"]


def test_the_explosion_bakes_its_ramp(tmp_path: Path) -> None:
    scene = parse_scene(explosion_raw())
    (asset,) = bake_scene(scene, tmp_path).assets
    assert asset.kind == "ramp"
    data = np.fromfile(tmp_path / asset.file, dtype="<f4").reshape(256, 4)
    assert isinstance(scene.volume, Explosion)
    np.testing.assert_array_equal(data, lut_of(scene.volume.gradient).astype(np.float32))


def test_flame_assets_are_only_for_flames(tmp_path: Path) -> None:
    with pytest.raises(BakeError, match="only a flame"):
        flame_assets(parse_scene(explosion_raw()), tmp_path)
