"""`--out DIR/index.html`: the review page of a validation, read at a glance as a CI artifact.
Every failing case shows its message, and each image over its tolerances its render, its
golden reference and the FLIP heatmap side by side with its figures and the tolerances; a
timeout or a crash shows its message; modules that failed follow; passing cases are listed."""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import quote

from ..files import write_text
from .golden import CaseResult, ImageVerdict, case_id
from .reports import summary
from .results import FileResult

__all__ = ["REVIEW_PAGE", "write_review"]

REVIEW_PAGE = "index.html"

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em; background: #fafafa; color: #222; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em; }
.status { font-weight: bold; padding: 0.1em 0.5em; border-radius: 0.3em; color: white; }
.fail, .timeout, .crash { background: #b3261e; } .pass { background: #2e7d32; }
pre { background: #eee; padding: 0.6em; white-space: pre-wrap; }
.images { display: flex; gap: 1em; flex-wrap: wrap; }
figure { margin: 0; } figcaption { font-size: 0.85em; text-align: center; }
img { image-rendering: pixelated; width: 256px; border: 1px solid #ccc; background: #000; }
table { border-collapse: collapse; margin: 0.5em 0; }
td, th { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }
th { background: #eee; } td.over { color: #b3261e; font-weight: bold; }
"""


def _figure(folder: str, file: str, caption: str) -> str:
    source = f"cases/{quote(folder)}/{quote(file)}"
    return (
        f'<figure><img src="{source}" alt="{html.escape(caption)}">'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
    )


def _cell(value: float | None, limit: float, text: str) -> str:
    over = value is not None and value > limit
    return f'<td class="{"over" if over else ""}">{html.escape(text)}</td>'


def _image(case: CaseResult, image: ImageVerdict, tolerance: dict[str, float]) -> str:
    folder = case_id(Path(case.case))
    figures = "".join(
        _figure(folder, image.files[kind], caption)
        for kind, caption in (("render", "render"), ("reference", "reference"),
                              ("heatmap", "FLIP error (0 black to 1 white; NaN magenta)"))
        if kind in image.files
    )  # fmt: skip
    mean = image.mean_flip
    share = image.over_share
    largest = image.max_abs
    rows = (
        "<tr><th>mean FLIP</th><th>share over pixel FLIP</th><th>max abs</th>"
        "<th>NaN/Inf pixels</th></tr><tr>"
        + _cell(mean, tolerance["mean_flip"], f"{mean:.4g}" if mean is not None else "-")
        + _cell(share, tolerance["over_share"], f"{share:.3%}" if share is not None else "-")
        + _cell(largest, tolerance["max_abs"], f"{largest:.4g}" if largest is not None else "-")
        + _cell(image.nonfinite, tolerance["nonfinite"], str(image.nonfinite))
        + "</tr><tr>"
        + f"<td>&le; {tolerance['mean_flip']:g}</td>"
        + f"<td>&le; {tolerance['over_share']:g} over {tolerance['pixel_flip']:g}</td>"
        + f"<td>&le; {tolerance['max_abs']:g}</td><td>&le; {tolerance['nonfinite']:g}</td></tr>"
    )
    reference = html.escape(Path(image.reference).name) if image.reference else "none"
    return (
        f'<div class="image"><h3>{html.escape(image.name)} <small>against {reference}'
        f'</small></h3><div class="images">{figures}</div><table>{rows}</table></div>'
    )


def write_review(
    out: Path,
    results: Sequence[FileResult],
    cases: Sequence[CaseResult],
    tolerances: dict[str, dict[str, float]],
) -> Path:
    """Write `out/index.html` (the case images are already in `out/cases/ID/`); `tolerances`
    holds each case's (by its `case`) tolerance table."""
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>vkvol validate</title><style>{_STYLE}</style></head><body>",
        "<h1>vkvol validate</h1>",
        f"<p id='summary'>{html.escape(summary(results, cases))}</p>",
    ]
    failing = [c for c in cases if c.status != "pass"]
    for case in failing:
        parts.append(
            f"<section class='case' data-status='{case.status}'><h2>{html.escape(case.case)} "
            f"<span class='status {case.status}'>{case.status}</span></h2>"
        )
        if case.description:
            parts.append(f"<p>{html.escape(case.description)}</p>")
        parts.append(f"<pre>{html.escape(case.message)}</pre>")
        for image in case.images:
            if image.status == "fail" and image.files:
                parts.append(_image(case, image, tolerances[case.case]))
        parts.append("</section>")
    bad_modules = [r for r in results if r.status == "fail"]
    if bad_modules:
        parts.append("<h2>Modules that failed</h2>")
        for result in bad_modules:
            parts.append(
                f"<section class='module'><h3>{html.escape(result.label)} "
                f"({html.escape(result.stage)})</h3><pre>{html.escape(result.message)}</pre>"
                "</section>"
            )
    passed = [c for c in cases if c.status == "pass"]
    if passed:
        parts.append("<h2>Cases that passed</h2><ul>")
        parts += [
            f"<li>{html.escape(c.case)} ({len(c.images)} image(s), {c.seconds:.1f} s)</li>"
            for c in passed
        ]
        parts.append("</ul>")
    parts.append("</body></html>\n")
    return write_text(out / REVIEW_PAGE, "".join(parts))
