"""What CI reads of a validation: a text summary, GitHub Actions annotations (an error on the
pull request's line), JUnit XML (one test case per file: a failure, a skip, or a pass) and JSON
(every verdict as the runner gave it)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ElementTree
from collections import Counter
from collections.abc import Sequence

from .results import FileResult

__all__ = ["github_annotations", "json_report", "junit_xml", "summary", "text_report"]


def summary(results: Sequence[FileResult]) -> str:
    counts = Counter(r.status for r in results)
    return (
        f"{len(results)} module(s): {counts['pass']} passed, {counts['fail']} failed, "
        f"{counts['skip']} skipped (no main(): included by others)"
    )


def text_report(results: Sequence[FileResult]) -> str:
    """One line per file that did not pass (its message below it), then the summary."""
    lines = []
    for result in results:
        if result.status == "fail":
            lines.append(f"FAIL {result.label} ({result.stage})")
            lines += [f"  {text}" for text in result.message.splitlines()]
        elif result.status == "skip":
            lines.append(f"skip {result.label}: no main(), included by others")
    lines.append(summary(results))
    return "\n".join(lines)


def _escape(text: str, *, property_value: bool = False) -> str:
    """GitHub's workflow-command escaping (data: % CR LF; properties also : and ,)."""
    text = text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")
    if property_value:
        text = text.replace(":", "%3A").replace(",", "%2C")
    return text


def github_annotations(results: Sequence[FileResult]) -> str:
    """`::error file=F,line=L,title=T::message` for each place a failing file's message names,
    then the summary as a notice."""
    lines = []
    for result in results:
        if result.status != "fail":
            continue
        for place in result.places():
            lines.append(
                f"::error file={_escape(place.file, property_value=True)},line={place.line},"
                f"title={_escape(f'{result.stage} shader', property_value=True)}::"
                f"{_escape(place.message)}"
            )
    lines.append(f"::notice title=vkvol validate::{_escape(summary(results))}")
    return "\n".join(lines)


def junit_xml(results: Sequence[FileResult], name: str = "vkvol validate") -> bytes:
    """JUnit XML: one testsuite, one testcase per file (classname its stage)."""
    counts = Counter(r.status for r in results)
    suite = ElementTree.Element(
        "testsuite",
        name=name,
        tests=str(len(results)),
        failures=str(counts["fail"]),
        errors="0",
        skipped=str(counts["skip"]),
    )
    for result in results:
        case = ElementTree.SubElement(
            suite, "testcase", name=result.label, classname=f"shader.{result.stage or 'unknown'}"
        )
        if result.status == "fail":
            failure = ElementTree.SubElement(
                case, "failure", message=(result.message.splitlines() or [""])[0]
            )
            failure.text = result.message
        elif result.status == "skip":
            ElementTree.SubElement(case, "skipped", message="no main(): included by others")
    tree = ElementTree.ElementTree(ElementTree.Element("testsuites"))
    tree.getroot().append(suite)
    ElementTree.indent(tree)
    return ElementTree.tostring(tree.getroot(), encoding="utf-8", xml_declaration=True)


def json_report(results: Sequence[FileResult]) -> str:
    counts = Counter(r.status for r in results)
    document = {
        "files": [r.model_dump(exclude_none=True) for r in results],
        "passed": counts["pass"],
        "failed": counts["fail"],
        "skipped": counts["skip"],
    }
    return json.dumps(document, indent=2) + "\n"
