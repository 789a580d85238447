"""One job for a whole sweep (`vkvol.sweep.merge`): the points' ramps renamed by content, shared
where equal and apart where they differ."""

from __future__ import annotations

from pathlib import Path

from support.paths import SCENES
from vkvol.job.build import build_job
from vkvol.job.stage import Stager
from vkvol.scene import load_scene
from vkvol.sweep import (
    merge_jobs,
)

FIREBALL = SCENES / "fireball.toml"


def test_merged_jobs_share_equal_ramps_and_keep_different_ones_apart(tmp_path: Path) -> None:
    stager = Stager(tmp_path)
    plain = build_job(load_scene(FIREBALL), "a", stager)
    same = build_job(load_scene(FIREBALL, ["volume.density=2.0"]), "b", stager)
    other = build_job(
        load_scene(FIREBALL, ["volume.gradient=[[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]]"]), "c", stager
    )
    merged = merge_jobs([plain, same, other])
    assert [image.name for image in merged.images] == ["a", "b", "c"]
    luts = [image.volume.lut for image in merged.images]
    assert luts[0] == luts[1] != luts[2]
    assert set(merged.luts) == set(luts)
    assert merged.luts[luts[0]] == plain.luts["gradient"]
    assert merged.luts[luts[2]] == other.luts["gradient"]
