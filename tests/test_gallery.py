"""`vkvol gallery`: each scene's PNG and a markdown index; and the committed gallery in
docs/images/gallery, which the README shows."""

from __future__ import annotations

import re
from pathlib import Path

from support import REPO_ROOT, SCENES, png_size, run_cli
from vkvol.report.gallery import GalleryEntry, default_scenes, gallery_markdown, index_page

GALLERY = REPO_ROOT / "docs" / "images" / "gallery"
ROW = re.compile(
    r"^\| `(?P<name>[^`]+)` \| !\[(?P=name)\]\((?P<png>[^)]+)\) \| (?P<technique>\w+) \| "
    r"(?P<width>\d+)x(?P<height>\d+) \| (?P<gpu_ms>[\d.]+) \|$"
)


def rows(text: str) -> list[re.Match[str]]:
    return [m for line in text.splitlines() if (m := ROW.match(line))]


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
    done = run_cli("gallery", "--out", tmp_path / "g", SCENES / "user-volume.toml", copy)
    assert done.returncode == 2
    assert "would both be user-volume.png" in done.stderr
    assert not (tmp_path / "g").exists()


def test_the_markdown() -> None:
    entries = [
        GalleryEntry("flame", "compute", 256, 384, 12.345),
        GalleryEntry("slices", "slices", 8, 4, None),
    ]
    text = gallery_markdown(entries, "a GPU", image_prefix="docs/g/")
    assert text.splitlines()[:4] == [
        "| scene | picture | technique | size | gpu_ms |",
        "| --- | --- | --- | --- | --- |",
        "| `flame` | ![flame](docs/g/flame.png) | compute | 256x384 | 12.3 |",
        "| `slices` | ![slices](docs/g/slices.png) | slices | 8x4 | ? |",
    ]
    assert text.endswith("on a GPU, validation layers off.\n")
    assert index_page(entries, None).startswith("# Gallery\n")


# ---------------------------------------------------------------------------------------------
# The committed gallery


def test_the_committed_gallery_has_every_scene() -> None:
    names = [path.stem for path in default_scenes()]
    assert names == [path.stem for path in sorted(SCENES.glob("*.toml"))]
    index = (GALLERY / "index.md").read_text()
    assert [m["name"] for m in rows(index)] == names, (
        "rerun vkvol gallery --out docs/images/gallery"
    )
    for match in rows(index):
        path = GALLERY / match["png"]
        assert png_size(path) == (int(match["width"]), int(match["height"])), path
    assert sorted(p.name for p in GALLERY.glob("*.png")) == sorted(f"{n}.png" for n in names)


def test_the_readme_shows_the_gallery() -> None:
    readme = (REPO_ROOT / "README.md").read_text()
    start = readme.index("\n## Gallery\n")
    end = readme.find("\n## ", start + 1)
    shown = rows(readme[start : end if end != -1 else None])
    index = rows((GALLERY / "index.md").read_text())
    assert [m["name"] for m in shown] == [m["name"] for m in index]
    for match, listed in zip(shown, index, strict=True):
        assert match["png"] == f"docs/images/gallery/{listed['png']}", "relative to the README"
        assert (REPO_ROOT / match["png"]).is_file()
        keys = ("technique", "width", "height", "gpu_ms")
        assert [match[k] for k in keys] == [listed[k] for k in keys], "the index's content"
