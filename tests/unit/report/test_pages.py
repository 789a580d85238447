"""report.md and report.html (`vkvol.report.pages`): every point and the front in tables, the
pictures linked relatively, the scene's name escaped; and the report of an empty sweep."""

from __future__ import annotations

from html.parser import HTMLParser
from pathlib import Path

from PIL import Image
from support.sweep_summary import GRID, H, W, make_summary
from vkvol.report import (
    recommendation_text,
    write_html,
    write_markdown,
    write_report,
)
from vkvol.report.contact import (
    contact_layout,
)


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
        "left_out",
    }  # fmt: skip
    assert files["left_out"] == {}  # every picture's packages are installed here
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
