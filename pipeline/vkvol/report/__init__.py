"""The report of a parameter sweep: results.csv, a Pareto plot of GPU time against error, a
contact sheet of the previews, flipbook atlases of swept time, and report.md and report.html
that gather them. Pure Python over the files a sweep wrote: the points' EXRs and PNGs, named
relative to the sweep's output folder. Every file is written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..optional import PICTURE_MODULES, distribution, missing
from .contact import write_contact_sheet
from .flipbook import straight_srgb8, write_flipbook
from .pages import write_html, write_markdown
from .plot import error_floor, write_pareto_png
from .results_csv import results_columns, write_results_csv
from .summary import PointResult, SweepSummary, format_value, recommendation_text

__all__ = [
    "PointResult",
    "SweepSummary",
    "error_floor",
    "format_value",
    "recommendation_text",
    "results_columns",
    "straight_srgb8",
    "write_contact_sheet",
    "write_flipbook",
    "write_html",
    "write_markdown",
    "write_pareto_png",
    "write_report",
    "write_results_csv",
]


def write_report(out_dir: Path, summary: SweepSummary) -> dict[str, Any]:
    """Every report file of the sweep in `out_dir`: results.csv, pareto.png, contact.png, the
    flipbooks (when volume.time is swept), report.md and report.html. Returns their paths:
    results_csv, report_md, report_html, pareto_png, contact_png and flipbook (a list), and
    left_out: the pictures not drawn, each with why (its Python packages are not installed)."""
    out_dir = Path(out_dir)
    files: dict[str, Any] = {"results_csv": write_results_csv(out_dir, summary), "left_out": {}}
    for key, writer in (("pareto_png", write_pareto_png), ("contact_png", write_contact_sheet)):
        absent = missing(*PICTURE_MODULES[key])
        if absent:
            # Where the packages a picture is drawn with are not installed (the bundle), the
            # report says what is left out and why rather than failing the scored sweep.
            names = ", ".join(distribution(m) for m in absent)
            files["left_out"][key] = f"not drawn: {names} not installed here"
        files[key] = None if absent else writer(out_dir, summary)
    # A flipbook without Pillow is still its EXR atlas and index (write_flipbook leaves the PNG).
    files["flipbook"] = write_flipbook(out_dir, summary)
    if "volume.time" in summary.params and missing("PIL"):
        files["left_out"]["flipbook"] = (
            "the PNG not drawn, the EXR atlas written: pillow not installed here"
        )
    files["report_md"] = write_markdown(out_dir, summary, files)
    files["report_html"] = write_html(out_dir, summary, files)
    return files
