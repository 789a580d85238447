"""What CI reads of a validation: a text summary, GitHub Actions annotations (an error on the
pull request's line), JUnit XML (a testsuite of modules and one of test cases: a failure, an
error for a timeout or a crash, a skip, or a pass) and JSON (every verdict)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ElementTree
from collections import Counter
from collections.abc import Sequence

from .golden import CaseResult
from .results import FileResult

__all__ = ["github_annotations", "json_report", "junit_xml", "summary", "text_report"]

# The statuses that fail a run, as a report names them.
_FAILING = {"fail": "FAIL", "timeout": "TIMEOUT", "crash": "CRASH"}


def summary(results: Sequence[FileResult], cases: Sequence[CaseResult] = ()) -> str:
    counts = Counter(r.status for r in results)
    lines = []
    if results or not cases:
        lines.append(
            f"{len(results)} module(s): {counts['pass']} passed, {counts['fail']} failed, "
            f"{counts['skip']} skipped (no main(): included by others)"
        )
    if cases:
        done = Counter(c.status for c in cases)
        lines.append(
            f"{len(cases)} case(s): {done['pass']} passed, {done['fail']} failed, "
            f"{done['timeout']} timed out, {done['crash']} crashed"
        )
    return "; ".join(lines)


def _case_lines(case: CaseResult) -> list[str]:
    lines = []
    if case.status in _FAILING:
        lines.append(f"{_FAILING[case.status]} {case.label} (case, {case.seconds:.1f} s)")
        lines += [f"  {text}" for text in case.message.splitlines()]
        for image in case.images:
            if image.files:
                lines.append(f"  review: {image.name}: {', '.join(image.files.values())}")
    for path in case.updated:
        lines.append(f"updated {path}")
    for size in case.pipelines:
        lines.append(
            f"  {case.label}: {size.technique} pipeline {size.spirv_bytes} bytes, "
            f"{size.instructions} instructions ({size.change()})"
        )
    return lines


def text_report(results: Sequence[FileResult], cases: Sequence[CaseResult] = ()) -> str:
    """One line per module or case that did not pass (its message below it), the SPIR-V size of
    each case's pipelines, then the summary."""
    lines = []
    for result in results:
        if result.status == "fail":
            lines.append(f"FAIL {result.label} ({result.stage})")
            lines += [f"  {text}" for text in result.message.splitlines()]
        elif result.status == "skip":
            lines.append(f"skip {result.label}: no main(), included by others")
    for case in cases:
        lines += _case_lines(case)
    lines.append(summary(results, cases))
    return "\n".join(lines)


def _escape(text: str, *, property_value: bool = False) -> str:
    """GitHub's workflow-command escaping (data: % CR LF; properties also : and ,)."""
    text = text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")
    if property_value:
        text = text.replace(":", "%3A").replace(",", "%2C")
    return text


def github_annotations(results: Sequence[FileResult], cases: Sequence[CaseResult] = ()) -> str:
    """`::error file=F,line=L,title=T::message` for each place a failing module's or case's
    message names, then the summary as a notice."""
    lines = []
    failing: list[FileResult | CaseResult] = [r for r in results if r.status == "fail"]
    failing += [c for c in cases if c.status in _FAILING]
    for result in failing:
        title = f"{result.stage} shader" if isinstance(result, FileResult) else "vkvol test case"
        if isinstance(result, CaseResult) and result.status != "fail":
            title = f"vkvol test case: {result.status}"
        for place in result.places():
            lines.append(
                f"::error file={_escape(place.file, property_value=True)},line={place.line},"
                f"title={_escape(title, property_value=True)}::{_escape(place.message)}"
            )
    lines.append(f"::notice title=vkvol validate::{_escape(summary(results, cases))}")
    return "\n".join(lines)


def junit_xml(
    results: Sequence[FileResult], cases: Sequence[CaseResult] = (), name: str = "vkvol validate"
) -> bytes:
    """JUnit XML: a testsuite of modules (one testcase per module, classname its stage) and, when
    there are cases, one of test cases (a timeout or a crash is an error, not a failure)."""
    root = ElementTree.Element("testsuites")
    counts = Counter(r.status for r in results)
    suite = ElementTree.SubElement(
        root,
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
    if cases:
        done = Counter(c.status for c in cases)
        suite = ElementTree.SubElement(
            root,
            "testsuite",
            name=f"{name}: cases",
            tests=str(len(cases)),
            failures=str(done["fail"]),
            errors=str(done["timeout"] + done["crash"]),
            skipped=str(done["skip"]),
        )
        for result in cases:
            case = ElementTree.SubElement(
                suite, "testcase", name=result.label, classname="case", time=f"{result.seconds}"
            )
            first = (result.message.splitlines() or [""])[0]
            if result.status == "fail":
                ElementTree.SubElement(case, "failure", message=first).text = result.message
            elif result.status in ("timeout", "crash"):
                element = ElementTree.SubElement(case, "error", type=result.status, message=first)
                element.text = result.message
            elif result.status == "skip":
                ElementTree.SubElement(case, "skipped", message=first)
    tree = ElementTree.ElementTree(root)
    ElementTree.indent(tree)
    return ElementTree.tostring(root, encoding="utf-8", xml_declaration=True)


def json_report(results: Sequence[FileResult], cases: Sequence[CaseResult] = ()) -> str:
    counts = Counter(r.status for r in results)
    done = Counter(c.status for c in cases)
    document = {
        "files": [r.model_dump(exclude_none=True) for r in results],
        "passed": counts["pass"],
        "failed": counts["fail"],
        "skipped": counts["skip"],
        "cases": [c.model_dump(mode="json") for c in cases],
        "cases_passed": done["pass"],
        "cases_failed": done["fail"],
        "cases_timed_out": done["timeout"],
        "cases_crashed": done["crash"],
    }
    return json.dumps(document, indent=2) + "\n"
