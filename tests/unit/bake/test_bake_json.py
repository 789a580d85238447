"""`bake.json` of a folder that several bakes share: every scene's assets listed under its own
key (the scene file and its --set overrides), merged under the folder's lock, an unchanged
listing not rewritten, a listing of the earlier one-scene form taken in, and a file that is not
a listing refused rather than replaced."""

from __future__ import annotations

import fcntl
import json
import os
import threading
import time
from pathlib import Path

import pytest
from support.paths import SCENES
from vkvol.bake import MANIFEST_NAME, BakeError, bake_scene
from vkvol.scene import load_scene

FIREBALL = SCENES / "fireball.toml"
FLAME = SCENES / "flame.toml"


def bake(path: Path, out: Path, *overrides: str) -> dict:
    result = bake_scene(load_scene(path, overrides), out, scene_path=path, overrides=overrides)
    return {"key": result.key, "entry": result.manifest}


def listing(out: Path) -> dict:
    return json.loads((out / MANIFEST_NAME).read_text())


def test_two_scenes_baked_into_one_folder_are_both_listed(tmp_path: Path) -> None:
    fireball = bake(FIREBALL, tmp_path)
    flame = bake(FLAME, tmp_path)
    scenes = listing(tmp_path)["scenes"]
    assert list(scenes) == [str(FIREBALL.resolve()), str(FLAME.resolve())]
    assert scenes[fireball["key"]] == fireball["entry"] and scenes[flame["key"]] == flame["entry"]
    assert [a["kind"] for a in scenes[flame["key"]]["assets"]] == ["profile", "noise"]
    for entry in scenes.values():
        for asset in entry["assets"]:
            assert (tmp_path / asset["file"]).is_file(), asset
    # The same bake again changes nothing; other overrides are another entry beside it.
    before = (tmp_path / MANIFEST_NAME).stat().st_mtime_ns
    time.sleep(0.01)
    assert bake(FIREBALL, tmp_path) == fireball
    assert (tmp_path / MANIFEST_NAME).stat().st_mtime_ns == before
    denser = bake(FIREBALL, tmp_path, "volume.gradient=[[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]]")
    assert denser["key"] == (
        f"{FIREBALL.resolve()} --set volume.gradient=[[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]]"
    )
    assert list(listing(tmp_path)["scenes"]) == [fireball["key"], flame["key"], denser["key"]]


def test_bake_json_is_merged_under_the_folders_lock(tmp_path: Path) -> None:
    bake(FLAME, tmp_path)
    done: list[dict] = []
    folder = os.open(tmp_path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(folder, fcntl.LOCK_EX)  # as another bake merging its entry holds it
        other = threading.Thread(target=lambda: done.append(bake(FIREBALL, tmp_path)))
        other.start()
        other.join(timeout=1.0)
        assert other.is_alive() and not done, "the bake waits for the lock"
        assert list(listing(tmp_path)["scenes"]) == [str(FLAME.resolve())]
    finally:
        os.close(folder)  # releases the lock
    other.join(timeout=30)
    assert done and list(listing(tmp_path)["scenes"]) == [
        str(FLAME.resolve()),
        str(FIREBALL.resolve()),
    ]
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_a_listing_of_one_scene_is_taken_in(tmp_path: Path) -> None:
    flame = bake(FLAME, tmp_path)
    # The form bake.json had before it listed several scenes.
    old = {"version": 1, **flame["entry"]}
    (tmp_path / MANIFEST_NAME).write_text(json.dumps(old))
    fireball = bake(FIREBALL, tmp_path)
    scenes = listing(tmp_path)["scenes"]
    assert scenes == {flame["key"]: flame["entry"], fireball["key"]: fireball["entry"]}


@pytest.mark.parametrize("text", ["{not json", '["a list"]', '{"scenes": 3}'])
def test_a_bake_json_that_is_no_listing_is_refused_not_replaced(tmp_path: Path, text: str) -> None:
    (tmp_path / MANIFEST_NAME).write_text(text)
    with pytest.raises(BakeError) as caught:
        bake(FIREBALL, tmp_path)
    assert str(caught.value).startswith(f"{tmp_path / MANIFEST_NAME}: not a bake.json listing")
    assert str(caught.value).endswith("; move it away to bake into this folder")
    assert (tmp_path / MANIFEST_NAME).read_text() == text
