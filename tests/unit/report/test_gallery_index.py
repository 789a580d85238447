"""The gallery's index page (`vkvol.report.gallery`), and the committed gallery in
docs/images/gallery: a picture of every example scene at its size, listed in the index, which the
README shows."""

from __future__ import annotations

from support.gallery import GALLERY, rows
from support.images import png_size
from support.paths import REPO_ROOT, SCENES
from vkvol.report.gallery import GalleryEntry, default_scenes, gallery_markdown, index_page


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
