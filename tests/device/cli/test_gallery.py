"""`vkvol gallery` end to end: each scene's PNG at its size and a markdown index naming its
technique and time, only those files written; a failing scene writes no index; two scenes of one
name are refused before anything renders."""

from __future__ import annotations

from pathlib import Path

from support.gallery import rows
from support.images import png_size
from support.paths import SCENES
from support.runner import run_cli


def test_the_gallery_renders_each_scene(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "gallery"
    scenes = [SCENES / "homogeneous-box.toml", SCENES / "user-volume.toml"]
    done = run_cli("gallery", "--out", out, *scenes, "--validation", runner=runner)
    assert done.returncode == 0, done.describe()
    assert sorted(p.name for p in out.iterdir()) == [
        "homogeneous-box.png",
        "index.md",
        "user-volume.png",
    ], "only the pictures and the index: no EXR, job or manifest"
    assert png_size(out / "homogeneous-box.png") == (320, 240)
    assert png_size(out / "user-volume.png") == (256, 256)
    index = (out / "index.md").read_text()
    found = rows(index)
    assert [(m["name"], m["png"], m["technique"], m["width"], m["height"]) for m in found] == [
        ("homogeneous-box", "homogeneous-box.png", "compute", "320", "240"),
        ("user-volume", "user-volume.png", "compute", "256", "256"),
    ]
    assert all(float(m["gpu_ms"]) > 0 for m in found)
    assert "| scene | picture | technique | size | gpu_ms |" in index
    assert "validation layers on" in index


def test_the_gallery_names_the_technique(runner: Path, tmp_path: Path) -> None:
    scene = tmp_path / "slices.toml"
    text = (SCENES / "homogeneous-box.toml").read_text()
    scene.write_text(text.replace("[render]\n", '[render]\ntechnique = "slices"\n'))
    done = run_cli("gallery", "--out", tmp_path / "g", scene, runner=runner)
    assert done.returncode == 0, done.describe()
    ((match),) = rows((tmp_path / "g" / "index.md").read_text())
    assert (match["name"], match["technique"]) == ("slices", "slices")


def test_a_failing_scene_writes_no_index(runner: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\n")
    out = tmp_path / "g"
    done = run_cli("gallery", "--out", out, SCENES / "user-volume.toml", bad, runner=runner)
    assert done.returncode == 2, done.describe()
    assert "bad.toml: image: missing (required)" in done.stderr
    assert "1 of 2 scenes failed" in done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["user-volume.png"]


def test_two_scenes_of_one_name_are_refused(runner: Path, tmp_path: Path) -> None:
    (tmp_path / "a").mkdir()
    copy = tmp_path / "a" / "user-volume.toml"
    copy.write_text((SCENES / "user-volume.toml").read_text())
    done = run_cli("gallery", "--out", tmp_path / "g", SCENES / "user-volume.toml", copy,
                   runner=runner)  # fmt: skip
    assert done.returncode == 2
    assert "would both be user-volume.png" in done.stderr
    assert not (tmp_path / "g").exists()
