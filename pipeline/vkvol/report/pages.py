"""`report.md` and `report.html`: the header, the recommendation, the skipped points, the
Pareto front, every point and the pictures, linked relatively."""

from __future__ import annotations

import html
import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from ..files import write_text
from .summary import (
    SweepSummary,
    error_text,
    format_value,
    metric_label,
    ms_text,
    point_error,
    recommendation_text,
    relative_link,
)

__all__ = ["write_html", "write_markdown"]


def _point_row(summary: SweepSummary, position: int) -> dict[str, str]:
    """The all-points table's cells of one point, as text."""
    p = summary.points[position]
    mark = ("★" if position in summary.pareto else "") + (
        " recommended" if position == summary.recommended else ""
    )
    cells = {"front": mark.strip(), "name": p.name}
    for k in summary.params:
        cells[k] = format_value(p.values[k]) if k in p.values else ""
    cells |= {
        "series": p.series,
        "GPU ms": ms_text(p.gpu_ms),
        "CPU ms": ms_text(p.cpu_ms),
        "Msamples/s": f"{p.samples_per_second / 1e6:.4g}",
        "RMSE": error_text(p.rmse),
        "max abs": error_text(p.max_abs),
        "FLIP": error_text(p.flip),
    }
    return cells


def _front_row(summary: SweepSummary, position: int) -> dict[str, str]:
    p = summary.points[position]
    label = metric_label(summary.budget_metric)
    cells = {"name": p.name}
    cells |= {k: format_value(p.values[k]) if k in p.values else "" for k in summary.params}
    cells |= {
        "series": p.series,
        "GPU ms": ms_text(p.gpu_ms),
        label: error_text(point_error(p, summary.budget_metric)),
        "within budget": "yes" if point_error(p, summary.budget_metric) <= summary.budget else "no",
    }
    return cells


def _pictures(out_dir: Path, files: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(caption, relative link) of the pictures among `files` that exist."""
    pictures = []
    for key, caption in (("pareto_png", "Pareto front"), ("contact_png", "Contact sheet")):
        if files.get(key) is not None:
            pictures.append((caption, relative_link(Path(files[key]), out_dir)))
    for path in map(Path, files.get("flipbook") or []):
        if path.suffix == ".png":
            pictures.append((_flipbook_caption(path), relative_link(path, out_dir)))
    return pictures


# The file each picture of `files` is written as, for naming one that was not drawn.
_PICTURE_FILES = {"pareto_png": "pareto.png", "contact_png": "contact.png", "flipbook": "flipbook"}


def _left_out(files: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(file, why) of the pictures not drawn (their Python packages are not installed)."""
    return [(_PICTURE_FILES.get(k, k), why) for k, why in (files.get("left_out") or {}).items()]


def _flipbook_caption(png: Path) -> str:
    """ "Flipbook of volume.time (render.steps = 16)", from the flipbook's JSON beside it."""
    try:
        index = json.loads(png.with_suffix(".json").read_text(encoding="utf-8"))
        group = ", ".join(f"{k} = {format_value(v)}" for k, v in index["group"].items())
        frames = len(index["frames"])
        return f"Flipbook of {index['time_key']}, {frames} frames" + (
            f" ({group})" if group else ""
        )
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return f"Flipbook {png.stem}"


def _header_items(summary: SweepSummary) -> list[tuple[str, str]]:
    label = metric_label(summary.budget_metric)
    resumed = sum(p.resumed for p in summary.points)
    how = "zipped" if summary.zip else "grid"
    return [
        ("scene", summary.scene),
        ("device", summary.device),
        ("driver", summary.driver),
        ("swept", f"{', '.join(summary.params)} ({how}, {len(summary.points)} points)"),
        ("repeats", f"{summary.repeat} (GPU ms is the median)"),
        ("reference", summary.reference),
        ("budget", f"{label} <= {summary.budget:g}"),
        ("resumed", f"{resumed} point(s) reused from an earlier run") if resumed else ("", ""),
    ]


_MD_SPECIAL = re.compile(r"([\\`*<>|])")


def _md(text: str) -> str:
    """Text for markdown, on one line, with the characters that could start a tag, code,
    emphasis or end a table cell backslash-escaped (CommonMark shows them as they are)."""
    return _MD_SPECIAL.sub(r"\\\1", " ".join(str(text).split()))


def _md_alt(text: str) -> str:
    """Text for a markdown image's [alt text]: brackets escaped as well."""
    return _md(text).replace("[", r"\[").replace("]", r"\]")


def _md_table(rows: Sequence[Mapping[str, str]], links: Sequence[str] | None = None) -> str:
    if not rows:
        return "(none)\n"
    header = list(rows[0])
    if links is not None:
        header.append("png")
    lines = [
        "| " + " | ".join(_md(h) for h in header) + " |",
        "|" + " --- |" * len(header),
    ]
    for number, row in enumerate(rows):
        cells = [_md(v) for v in row.values()]
        if links is not None:
            cells.append(f"[png]({quote(links[number])})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_markdown(out_dir: Path, summary: SweepSummary, files: Mapping[str, Any]) -> Path:
    """out_dir/report.md: the header, the recommendation, the skipped points, the Pareto front,
    every point (★ on the front) and the pictures among `files`, linked relatively."""
    out_dir = Path(out_dir)
    parts = [f"# Sweep of {_md(summary.scene)}\n"]
    for key, value in _header_items(summary):
        if key:
            parts.append(f"- **{key}**: {_md(value)}")
    if summary.reference_exr:
        parts.append(
            f"- **reference image**: [{_md(summary.reference_exr)}]({quote(summary.reference_exr)})"
        )
    parts.append(f"\n**{_md(recommendation_text(summary))}**\n")
    if summary.skipped:
        parts.append(f"## Skipped ({len(summary.skipped)})\n")
        parts += [f"- {_md(line)}" for line in summary.skipped]
    if summary.failed:
        parts.append(f"## Failed ({len(summary.failed)})\n")
        parts += [f"- {_md(line)}" for line in summary.failed]
        parts.append("")
    parts.append(f"## Pareto front ({len(summary.pareto)} points)\n")
    parts.append(_md_table([_front_row(summary, i) for i in summary.pareto]))
    parts.append(f"## All points ({len(summary.points)})\n")
    rows = [_point_row(summary, i) for i in range(len(summary.points))]
    parts.append(_md_table(rows, [p.png for p in summary.points]))
    pictures = _pictures(out_dir, files)
    left_out = _left_out(files)
    if pictures or left_out:
        parts.append("## Pictures\n")
        parts += [
            f"### {_md(caption)}\n\n![{_md_alt(caption)}]({quote(link)})\n"
            for caption, link in pictures
        ]
        parts += [f"- **{_md(name)}**: {_md(why)}" for name, why in left_out]
    return write_text(out_dir / "report.md", "\n".join(parts).rstrip("\n") + "\n")


_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em; color: #222; background: #fafafa; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
dl { display: grid; grid-template-columns: max-content auto; gap: 0.2em 1em; }
dt { font-weight: bold; } dd { margin: 0; }
.recommendation { font-weight: bold; padding: 0.6em; background: #fff3e0;
  border-left: 4px solid #ff9900; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; } td.text { text-align: left; }
tr.recommended td { background: #fff3e0; font-weight: bold; }
figure { margin: 1em 0; } img { max-width: 100%; border: 1px solid #ccc; }
"""


def _html_table(
    table_id: str,
    rows: Sequence[Mapping[str, str]],
    recommended: Sequence[bool],
    links: Sequence[str] | None = None,
) -> str:
    e = html.escape
    if not rows:
        return f'<p id="{table_id}">(none)</p>'
    header = list(rows[0]) + (["png"] if links is not None else [])
    out = [f'<table id="{table_id}">', "<thead><tr>"]
    out += [f"<th>{e(h)}</th>" for h in header]
    out.append("</tr></thead>\n<tbody>")
    numeric = {"GPU ms", "CPU ms", "Msamples/s", "RMSE", "max abs", "FLIP"}
    for number, row in enumerate(rows):
        attributes = ' class="recommended"' if recommended[number] else ""
        cells = [
            f"<td>{e(v)}</td>" if k in numeric else f'<td class="text">{e(v)}</td>'
            for k, v in row.items()
        ]
        if links is not None:
            href = e(quote(links[number]))
            cells.append(f'<td class="text"><a href="{href}">png</a></td>')
        out.append(f"<tr{attributes}>{''.join(cells)}</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def write_html(out_dir: Path, summary: SweepSummary, files: Mapping[str, Any]) -> Path:
    """out_dir/report.html: report.md's content as one self-contained page (inline CSS, every
    text escaped, relative links)."""
    e = html.escape
    out_dir = Path(out_dir)
    title = f"Sweep of {summary.scene}"
    body = [f"<h1>{e(title)}</h1>", "<dl>"]
    for key, value in _header_items(summary):
        if key:
            body.append(f"<dt>{e(key)}</dt><dd>{e(value)}</dd>")
    if summary.reference_exr:
        href = e(quote(summary.reference_exr))
        body.append(
            f'<dt>reference image</dt><dd><a href="{href}">{e(summary.reference_exr)}</a></dd>'
        )
    body.append("</dl>")
    body.append(f'<p class="recommendation">{e(recommendation_text(summary))}</p>')
    if summary.skipped:
        body.append(f"<h2>Skipped ({len(summary.skipped)})</h2>")
        body.append("<ul>" + "".join(f"<li>{e(line)}</li>" for line in summary.skipped) + "</ul>")
    if summary.failed:
        body.append(f"<h2>Failed ({len(summary.failed)})</h2>")
        body.append("<ul>" + "".join(f"<li>{e(line)}</li>" for line in summary.failed) + "</ul>")
    body.append(f"<h2>Pareto front ({len(summary.pareto)} points)</h2>")
    body.append(
        _html_table(
            "front",
            [_front_row(summary, i) for i in summary.pareto],
            [i == summary.recommended for i in summary.pareto],
        )
    )
    body.append(f"<h2>All points ({len(summary.points)})</h2>")
    positions = range(len(summary.points))
    body.append(
        _html_table(
            "points",
            [_point_row(summary, i) for i in positions],
            [i == summary.recommended for i in positions],
            [p.png for p in summary.points],
        )
    )
    pictures = _pictures(out_dir, files)
    left_out = _left_out(files)
    if pictures or left_out:
        body.append("<h2>Pictures</h2>")
        body += [f"<p><b>{e(name)}</b>: {e(why)}</p>" for name, why in left_out]
        for caption, link in pictures:
            body.append(
                f'<figure><a href="{e(quote(link))}"><img src="{e(quote(link))}" '
                f'alt="{e(caption)}"></a><figcaption>{e(caption)}</figcaption></figure>'
            )
    page = (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{e(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )
    return write_text(out_dir / "report.html", page)
