"""The sweep report writer on a small sweep of real EXR and PNG files."""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import math
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import OpenEXR
import pytest
from PIL import Image
from vkvol.report import (
    PointResult,
    SweepSummary,
    error_floor,
    format_value,
    recommendation_text,
    write_contact_sheet,
    write_flipbook,
    write_html,
    write_markdown,
    write_pareto_png,
    write_report,
    write_results_csv,
)
from vkvol.report.contact import (
    CONTACT_BORDER,
    CONTACT_LABEL_HEIGHT,
    CONTACT_PAD,
    CONTACT_RECOMMENDED_RGB,
    contact_layout,
    contact_origin,
)
from vkvol.sweep import cheapest_within, pareto_front

W, H = 16, 12
F32 = npt.NDArray[np.float32]

# Per point: GPU ms and FLIP (one exactly 0: a point identical to the reference).
TIMES_FLIPS = [(5.0, 0.08), (9.0, 0.02), (12.5, 0.004), (20.0, 0.0), (30.0, 0.01), (40.0, 0.05)]


def frame(number: int, width: int = W, height: int = H) -> F32:
    """A premultiplied RGBA frame that differs per frame and per pixel (so that a block put in
    the wrong place or flipped is caught): alpha 0.25 + 0.1 * number, the first two columns
    alpha 0 with emission left in rgb, as an additive volume has."""
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    alpha = np.full((height, width), 0.25 + 0.1 * number, dtype=np.float32)
    colour = np.array([0.9, 0.5, 0.2], dtype=np.float32) * (0.5 + 0.08 * number)
    rgb = colour * alpha[..., None] + (0.002 * x + 0.0005 * y)[..., None]
    alpha[:, :2] = 0.0
    rgb[:, :2] = 0.03 * (number + 1)
    return np.concatenate([rgb, alpha[..., None]], axis=-1).astype(np.float32)


def srgb8_straight(premultiplied: F32) -> npt.NDArray[np.uint8]:
    """The preview conversion, written out independently of the module."""
    rgba = premultiplied.astype(np.float64)
    a = rgba[..., 3:4]
    rgb = np.where(a > 0, rgba[..., :3] / np.where(a > 0, a, 1), rgba[..., :3])
    rgb = np.clip(rgb, 0, 1)
    srgb = np.where(rgb <= 0.0031308, 12.92 * rgb, 1.055 * rgb ** (1 / 2.4) - 0.055)
    out = np.concatenate([srgb, np.clip(a, 0, 1)], axis=-1)
    return np.round(out * 255).astype(np.uint8)


def write_exr(path: Path, rgba: F32) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {"RGBA": rgba}).write(str(path))


def read_exr(path: Path) -> F32:
    return np.asarray(OpenEXR.File(str(path)).channels()["RGBA"].pixels, dtype=np.float32)


def make_summary(
    out_dir: Path,
    params: dict[str, list[Any]],
    scene: str = "scenes/fireball.toml",
    budget: float = 0.01,
    sizes: dict[int, tuple[int, int]] | None = None,
) -> SweepSummary:
    """A grid sweep over `params` with real frames under out_dir/points, its front and
    recommendation computed as `vkvol sweep` does."""
    keys = list(params)
    points = []
    for index, combo in enumerate(itertools.product(*params.values())):
        name = f"p{index:04d}"
        gpu_ms, flip = TIMES_FLIPS[index % len(TIMES_FLIPS)]
        width, height = (sizes or {}).get(index, (W, H))
        pixels = frame(index, width, height)
        write_exr(out_dir / "points" / f"{name}.exr", pixels)
        Image.fromarray(srgb8_straight(pixels), "RGBA").save(out_dir / "points" / f"{name}.png")
        points.append(
            PointResult(
                index=index,
                name=name,
                values=dict(zip(keys, combo, strict=True)),
                series="compute+jitter" if index % 2 else "compute",
                technique="compute",
                gpu_ms=gpu_ms + index * 1e-3,
                gpu_ms_runs=[gpu_ms, gpu_ms + 0.1, gpu_ms - 0.1],
                cpu_ms=gpu_ms * 3,
                samples=W * H * 64,
                samples_per_second=W * H * 64 / (gpu_ms / 1e3),
                rmse=flip / 2,
                max_abs=flip * 3,
                flip=flip,
                exr=f"points/{name}.exr",
                png=f"points/{name}.png",
                shader_hash=f"sh{index}",
                key=f"k{index}",
                resumed=index == 1,
            )
        )
    table = [{"gpu_ms": p.gpu_ms, "flip": p.flip} for p in points]
    return SweepSummary(
        scene=scene,
        device="llvmpipe (LLVM 15.0.6, 256 bits)",
        driver="Mesa 23.2.1",
        params=keys,
        zip=False,
        repeat=3,
        budget_metric="flip",
        budget=budget,
        reference="fp64 integration, 512 steps",
        reference_exr="reference.exr",
        points=points,
        skipped=['point 9 (render.technique = "slices"): slices cannot jitter'],
        pareto=pareto_front(table),
        recommended=cheapest_within(table, budget),
    )


# time 3 x steps 2 x jitter 1: six points in two groups of three frames.
GRID = {"volume.time": [0.0, 0.5, 1.0], "render.steps": [16, 32], "render.jitter": [True]}


@pytest.fixture
def grid(tmp_path: Path) -> SweepSummary:
    return make_summary(tmp_path, GRID)


def test_values_are_formatted_as_toml() -> None:
    assert format_value(True) == "true" and format_value(False) == "false"
    assert format_value("slices") == '"slices"' and format_value('a"b') == '"a\\"b"'
    assert format_value([0, 0, 3.5]) == "[0, 0, 3.5]" and format_value(32) == "32"
    assert format_value(2.0) == "2.0" and format_value(math.inf) == "inf"


def test_recommendation_text(tmp_path: Path, grid: SweepSummary) -> None:
    # The cheapest within FLIP 0.01 is p0002 (12.5 ms, 0.004): time 0.5, steps 16.
    assert grid.recommended == 2
    assert recommendation_text(grid) == (
        "recommended: p0002 (volume.time = 0.5, render.steps = 16, render.jitter = true): "
        "12.5 ms GPU, FLIP 0.004 <= 0.01"
    )
    strict = make_summary(tmp_path / "strict", GRID, budget=-1.0)
    assert strict.recommended is None
    text = recommendation_text(strict)
    assert text.startswith("recommended: none within the budget FLIP <= -1")
    # The most accurate point is p0003 with FLIP exactly 0.
    assert "p0003 (volume.time = 0.5, render.steps = 32, render.jitter = true): FLIP 0" in text
    assert text.endswith("20 ms GPU")


def test_results_csv(tmp_path: Path, grid: SweepSummary) -> None:
    path = write_results_csv(tmp_path, grid)
    assert path == tmp_path / "results.csv"
    with open(path, newline="", encoding="utf-8") as file:
        reader = csv.DictReader(file)
        rows = list(reader)
        assert reader.fieldnames == [
            "index", "name", "volume.time", "render.steps", "render.jitter", "series",
            "technique", "gpu_ms", "cpu_ms", "samples", "samples_per_second", "rmse", "max_abs",
            "flip", "pareto", "recommended", "resumed", "shader_hash", "exr", "png",
        ]  # fmt: skip
    assert len(rows) == len(grid.points) == 6
    assert [r["name"] for r in rows] == [f"p{i:04d}" for i in range(6)]
    assert [r["render.steps"] for r in rows] == ["16", "32"] * 3
    assert [r["volume.time"] for r in rows] == ["0.0", "0.0", "0.5", "0.5", "1.0", "1.0"]
    assert {r["render.jitter"] for r in rows} == {"true"}
    # Fronts: 5 ms/0.08, 9 ms/0.02, 12.5 ms/0.004, 20 ms/0.
    assert [int(r["pareto"]) for r in rows] == [1, 1, 1, 1, 0, 0]
    assert [int(r["recommended"]) for r in rows] == [0, 0, 1, 0, 0, 0]
    assert [int(r["resumed"]) for r in rows] == [0, 1, 0, 0, 0, 0]
    assert float(rows[3]["flip"]) == 0.0 and float(rows[2]["gpu_ms"]) == grid.points[2].gpu_ms
    assert rows[4]["png"] == "points/p0004.png" and rows[4]["shader_hash"] == "sh4"

    # Lists as TOML arrays, strings bare.
    other = make_summary(
        tmp_path / "other", {"camera.eye": [[0, 0, 3.5]], "render.technique": ["slices"]}
    )
    with open(write_results_csv(tmp_path / "other", other), newline="", encoding="utf-8") as f:
        (row,) = list(csv.DictReader(f))
    assert row["camera.eye"] == "[0, 0, 3.5]" and row["render.technique"] == "slices"


def test_pareto_png_with_a_zero_error(tmp_path: Path, grid: SweepSummary) -> None:
    assert grid.points[3].flip == 0.0
    path = write_pareto_png(tmp_path, grid)
    with Image.open(path) as image:
        image.verify()
    with Image.open(path) as image:
        assert image.format == "PNG" and image.size == (1200, 800)
    assert error_floor([0.0, 0.004, 0.08]) == pytest.approx(0.0004)
    # Every error 0 and a budget of 0: the floor is 1e-6 and nothing breaks.
    for p in grid.points:
        p.flip = 0.0
    grid.budget = 0.0
    assert error_floor([p.flip for p in grid.points]) == 1e-6
    with Image.open(write_pareto_png(tmp_path / "zeros", grid)) as image:
        assert image.size == (1200, 800)
    assert not list(tmp_path.glob(".*tmp*")), "a temporary file was left behind"


def test_contact_sheet(tmp_path: Path, grid: SweepSummary) -> None:
    thumb = 64
    path = write_contact_sheet(tmp_path, grid, thumb=thumb)
    columns, rows, width, height = contact_layout(6, W, H, thumb)
    assert (columns, rows) == (3, 2)
    thumb_h = thumb * H // W  # 48
    assert width == 3 * (thumb + 2 * CONTACT_PAD)
    assert height == 2 * (thumb_h + 2 * CONTACT_PAD + CONTACT_LABEL_HEIGHT)
    with Image.open(path) as image:
        assert image.size == (width, height) and image.mode in ("RGB", "RGBA")
        pixels = np.asarray(image.convert("RGB")).astype(int)
    border = np.array(CONTACT_RECOMMENDED_RGB)
    for position in range(6):
        x, y = contact_origin(position, 6, W, H, thumb)
        assert (x, y) == (
            (position % 3) * (thumb + 2 * CONTACT_PAD) + CONTACT_PAD,
            (position // 3) * (thumb_h + 2 * CONTACT_PAD + CONTACT_LABEL_HEIGHT) + CONTACT_PAD,
        )
        ring = [
            pixels[y - CONTACT_BORDER // 2, x + thumb // 2],
            pixels[y + thumb_h + CONTACT_BORDER // 2, x + thumb // 2],
            pixels[y + thumb_h // 2, x - CONTACT_BORDER // 2],
            pixels[y + thumb_h // 2, x + thumb + CONTACT_BORDER // 2],
        ]
        is_border = [bool(np.all(c == border)) for c in ring]
        assert is_border == [position == grid.recommended] * 4, position
        # The thumbnail is the point's preview over the background: compare an inner pixel
        # (in the opaque-ish part, away from the alpha-0 columns) with the PNG composited.
        with Image.open(tmp_path / grid.points[position].png) as preview:
            rgba = np.asarray(preview.convert("RGBA")).astype(float) / 255
        cy, cx = H // 2, W // 2
        background = np.array(pixels[3, 3]) / 255  # a padding pixel
        expected = rgba[cy, cx, :3] * rgba[cy, cx, 3] + background * (1 - rgba[cy, cx, 3])
        got = pixels[y + cy * thumb_h // H + 1, x + cx * thumb // W + 1] / 255
        assert np.allclose(got, expected, atol=6 / 255), (position, got, expected)
    # Labels: some light text in the label area under the first thumbnail.
    x, y = contact_origin(0, 6, W, H, thumb)
    label = pixels[y + thumb_h + CONTACT_PAD : y + thumb_h + CONTACT_PAD + CONTACT_LABEL_HEIGHT]
    assert label[:, x : x + thumb].max() > 150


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
    assert not used.all() or rows * columns == n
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


class _Page(HTMLParser):
    """Counts the rows of each table's body and gathers the page's text."""

    def __init__(self) -> None:
        super().__init__()
        self.table: str | None = None
        self.in_body = False
        self.rows: dict[str, int] = {}
        self.text: list[str] = []
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        found = dict(attrs)
        if tag == "table":
            self.table = found.get("id") or "?"
            self.rows[self.table] = 0
        elif tag == "tbody":
            self.in_body = True
        elif tag == "tr" and self.in_body and self.table:
            self.rows[self.table] += 1
        elif tag in ("a", "img"):
            self.links.append(found.get("href") or found.get("src") or "")

    def handle_endtag(self, tag: str) -> None:
        if tag == "table":
            self.table = None
        elif tag == "tbody":
            self.in_body = False

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def test_report_pages(tmp_path: Path) -> None:
    summary = make_summary(tmp_path, GRID, scene="scenes/<b>bad</b> & odd|name.toml")
    files = write_report(tmp_path, summary)
    assert set(files) == {
        "results_csv", "report_md", "report_html", "pareto_png", "contact_png", "flipbook",
    }  # fmt: skip
    for key in ("results_csv", "report_md", "report_html", "pareto_png", "contact_png"):
        assert files[key].is_file() and files[key].parent == tmp_path
    assert len(files["flipbook"]) == 6
    with Image.open(files["contact_png"]) as image:
        assert image.size == contact_layout(6, W, H, 192)[2:]

    markdown = files["report_md"].read_text(encoding="utf-8")
    # Markdown backslash-escapes what could start a tag: the recommendation's "<=" too.
    assert recommendation_text(summary).replace("<", "\\<") in markdown
    section = markdown.split("## All points")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| ")]
    rows = [row for row in rows if not row.startswith("| ---")]
    assert len(rows) == 1 + len(summary.points)  # the header and a row per point
    for p in summary.points:
        assert sum(f"| {p.name} |" in row for row in rows) == 1
        assert f"[png]({p.png})" in section
    assert sum("★" in row for row in rows) == len(summary.pareto)
    assert "\\<b\\>bad\\</b\\> & odd\\|name.toml" in markdown and "slices cannot jitter" in markdown
    for picture in ("pareto.png", "contact.png", "flipbook-g0.png", "flipbook-g1.png"):
        assert f"]({picture})" in markdown

    page_text = files["report_html"].read_text(encoding="utf-8")
    assert "<b>bad</b>" not in page_text and "&lt;b&gt;bad&lt;/b&gt;" in page_text
    page = _Page()
    page.feed(page_text)
    page.close()
    assert page.rows["points"] == len(summary.points)
    assert page.rows["front"] == len(summary.pareto)
    text = "".join(page.text)
    assert "scenes/<b>bad</b> & odd|name.toml" in text  # escaped, so it reads back as given
    assert recommendation_text(summary) in text and "slices cannot jitter" in text
    for link in ("pareto.png", "contact.png", "flipbook-g0.png", "points/p0005.png"):
        assert link in page.links
    assert all(not link.startswith(("/", "http")) for link in page.links)

    # The page functions on their own, without a flipbook: no flipbook pictures named.
    md = write_markdown(tmp_path, summary, {"pareto_png": tmp_path / "pareto.png"})
    assert "flipbook" not in md.read_text(encoding="utf-8")
    assert "contact.png" not in write_html(tmp_path, summary, {}).read_text(encoding="utf-8")


def test_an_empty_sweep(tmp_path: Path) -> None:
    summary = make_summary(tmp_path, {"volume.time": []})
    assert summary.points == [] and summary.recommended is None
    assert recommendation_text(summary).startswith("recommended: none: the sweep has no points")
    files = write_report(tmp_path, summary)
    assert files["flipbook"] == []
    with Image.open(files["contact_png"]) as image:
        assert image.size == contact_layout(0, 4, 3, 192)[2:]
    with Image.open(files["pareto_png"]) as image:
        assert image.size == (1200, 800)
    page = _Page()
    page.feed(files["report_html"].read_text(encoding="utf-8"))
    assert "points" not in page.rows  # no table, a "(none)"
