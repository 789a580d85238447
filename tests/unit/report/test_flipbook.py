"""Flipbooks of swept time (`vkvol.report.flipbook`): an EXR and PNG atlas per group of the other
keys with a JSON index of every frame's cell, in time order; one for a zipped sweep; none
without time; frames of different sizes refused."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from support.images import read_exr
from support.sweep_summary import H, W, frame, make_summary, srgb8_straight
from vkvol.report import (
    SweepSummary,
    write_flipbook,
    write_report,
)


def _check_flipbook(out_dir: Path, index_path: Path, summary: SweepSummary, group: dict) -> None:
    """The flipbook JSON at index_path describes its EXR and PNG exactly."""
    index = json.loads(index_path.read_text(encoding="utf-8"))
    assert index["version"] == 1 and index["origin"] == "top-left"
    assert index["time_key"] == "volume.time" and index["group"] == group
    members = [p for p in summary.points if all(p.values[k] == v for k, v in group.items())]
    n = len(members)
    columns = math.ceil(math.sqrt(n))
    rows = math.ceil(n / columns)
    assert (index["columns"], index["rows"]) == (columns, rows)
    assert (index["frame_width"], index["frame_height"]) == (W, H)
    assert (index["width"], index["height"]) == (columns * W, rows * H)
    atlas = read_exr(out_dir / index["exr"])
    assert atlas.shape == (rows * H, columns * W, 4) and atlas.dtype == np.float32
    frames = index["frames"]
    times = [f["time"] for f in frames]
    assert times == sorted(p.values["volume.time"] for p in members) and len(frames) == n
    used = np.zeros(atlas.shape[:2], dtype=bool)
    for number, f in enumerate(frames):
        point = next(p for p in members if p.name == f["name"])
        assert f["index"] == number and f["point"] == point.index
        assert f["time"] == point.values["volume.time"]
        x, y = f["x"], f["y"]
        assert (x, y) == ((number % columns) * W, (number // columns) * H)
        assert (f["width"], f["height"]) == (W, H)
        assert f["uv"] == pytest.approx(
            [
                x / atlas.shape[1],
                y / atlas.shape[0],
                (x + W) / atlas.shape[1],
                (y + H) / atlas.shape[0],
            ]
        )
        block = atlas[y : y + H, x : x + W]
        assert np.array_equal(block, read_exr(out_dir / point.exr))
        assert np.array_equal(block, frame(point.index))
        used[y : y + H, x : x + W] = True
    assert used.sum() == n * W * H, "the frames cover their cells and nothing else"
    assert np.all(atlas[~used] == 0), "unused cells are transparent zero"
    with Image.open(out_dir / index["png"]) as image:
        assert image.mode == "RGBA" and image.size == (atlas.shape[1], atlas.shape[0])
        png = np.asarray(image).astype(int)
    assert np.abs(png - srgb8_straight(atlas).astype(int)).max() <= 1
    assert np.all(png[~used] == 0)


def test_flipbook_two_groups(tmp_path: Path, grid: SweepSummary) -> None:
    paths = write_flipbook(tmp_path, grid)
    names = sorted(p.name for p in paths)
    assert names == sorted(f"flipbook-g{g}.{ext}" for g in (0, 1) for ext in ("exr", "png", "json"))
    assert all(p.is_file() for p in paths) and not (tmp_path / "flipbook.json").exists()
    # Groups in order of first appearance: steps 16 then 32; three frames in 2 x 2, one unused.
    _check_flipbook(
        tmp_path, tmp_path / "flipbook-g0.json", grid, {"render.steps": 16, "render.jitter": True}
    )
    _check_flipbook(
        tmp_path, tmp_path / "flipbook-g1.json", grid, {"render.steps": 32, "render.jitter": True}
    )
    assert json.loads((tmp_path / "flipbook-g1.json").read_text())["png"] == "flipbook-g1.png"

    # A single group, written over the same folder: flipbook.*, the g0/g1 files removed.
    single = make_summary(tmp_path, {"volume.time": [2.0, 0.0, 1.0, 3.0, 0.5]})
    paths = write_flipbook(tmp_path, single)
    assert sorted(p.name for p in paths) == ["flipbook.exr", "flipbook.json", "flipbook.png"]
    assert not list(tmp_path.glob("flipbook-g*"))
    _check_flipbook(tmp_path, tmp_path / "flipbook.json", single, {})
    index = json.loads((tmp_path / "flipbook.json").read_text())
    assert [f["time"] for f in index["frames"]] == [0.0, 0.5, 1.0, 2.0, 3.0]
    assert (index["columns"], index["rows"]) == (3, 2)


def test_zipped_time_sweep_makes_one_flipbook(tmp_path: Path) -> None:
    """In a zipped sweep the other keys change with time: one flipbook of every frame, each
    cell naming its own values, not one flipbook per frame."""
    grid = make_summary(tmp_path, {"volume.time": [0.0, 1.0, 2.0], "volume.density": [1.0]})
    # The same frames as a zip: time and density pair up, point by point.
    for point, density in zip(grid.points, (4.0, 2.0, 1.0), strict=True):
        point.values["volume.density"] = density
    zipped = dataclasses.replace(grid, zip=True)
    paths = write_flipbook(tmp_path, zipped)
    assert sorted(p.name for p in paths) == ["flipbook.exr", "flipbook.json", "flipbook.png"]
    _check_flipbook(tmp_path, tmp_path / "flipbook.json", zipped, {})
    index = json.loads((tmp_path / "flipbook.json").read_text())
    assert [f["values"] for f in index["frames"]] == [
        {"volume.density": d} for d in (4.0, 2.0, 1.0)
    ]
    # Not zipped, the same values are three groups of one frame each.
    assert len(write_flipbook(tmp_path, dataclasses.replace(zipped, zip=False))) == 9


def test_no_flipbook_without_time(tmp_path: Path) -> None:
    summary = make_summary(tmp_path, {"render.steps": [16, 32, 64]})
    assert write_flipbook(tmp_path, summary) == []
    assert not list(tmp_path.glob("flipbook*"))


def test_flipbook_frames_of_different_sizes(tmp_path: Path) -> None:
    summary = make_summary(tmp_path, {"volume.time": [0.0, 1.0]}, sizes={1: (8, 6)})
    with pytest.raises(ValueError, match=r"p0000.*16x12.*p0001.*8x6"):
        write_flipbook(tmp_path, summary)


def test_without_pillow_the_atlas_is_written_without_its_png(
    tmp_path: Path, grid: SweepSummary, monkeypatch: pytest.MonkeyPatch
) -> None:
    write_flipbook(tmp_path, grid)  # with Pillow: the PNGs of an earlier report
    # As in the bundle: neither Pillow nor matplotlib (which needs Pillow) importable.
    for module in ("PIL", "matplotlib"):
        monkeypatch.setitem(sys.modules, module, None)
    paths = write_flipbook(tmp_path, grid)
    names = sorted(p.name for p in paths)
    assert names == sorted(f"flipbook-g{g}.{ext}" for g in (0, 1) for ext in ("exr", "json"))
    assert not list(tmp_path.glob("flipbook*.png")), "no stale PNG stays beside a new atlas"
    index = json.loads((tmp_path / "flipbook-g0.json").read_text())
    assert index["png"] is None
    atlas = read_exr(tmp_path / index["exr"])
    first = index["frames"][0]
    block = atlas[first["y"] : first["y"] + H, first["x"] : first["x"] + W]
    point = next(p for p in grid.points if p.name == first["name"])
    assert np.array_equal(block, read_exr(tmp_path / point.exr))
    report = write_report(tmp_path, grid)
    assert "pillow" in report["left_out"]["flipbook"]
    assert "pillow" in report["left_out"]["contact_png"]
    assert report["contact_png"] is None and report["pareto_png"] is None
    assert "flipbook" in (tmp_path / "report.md").read_text()
