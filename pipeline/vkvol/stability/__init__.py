"""`vkvol stability`: the hard-case suites of the shaders, run on the Vulkan device through the
runner's probe mode (the real shader code on the real driver), each case against an fp64
reference and a stated bound, reported as markdown.

Suites: the slab test (`ray_box`), the integrator (`integrate`) and Improved Noise (`noise`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .integrate import integration_suite
from .noise import noise_suite
from .probe import CaseResult, ProbeError, run_probe
from .ray_box import MAX_RANDOM_RAYS, ray_box_suite

__all__ = [
    "MAX_RANDOM_RAYS",
    "CaseResult",
    "ProbeError",
    "report_markdown",
    "run_probe",
    "run_suites",
]


def run_suites(
    runner: Path, random_rays: int = 1_000_000, validation: bool = True
) -> list[CaseResult]:
    return [
        *ray_box_suite(runner, random_rays, validation),
        *integration_suite(runner, validation),
        *noise_suite(runner, validation),
    ]


def report_markdown(rows: Sequence[CaseResult], device: str) -> str:
    failed = [r for r in rows if not r.passed]
    lines = [
        "# vkvol stability report",
        "",
        f"Device: {device}. {len(rows)} cases, {len(failed)} failed. Each case runs the shader "
        "code on the device (`vkvol-runner probe`) against an fp64 reference.",
        "",
        "| suite | case | measured | bound | result |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        verdict = "pass" if r.passed else "**FAIL**"
        lines.append(f"| {r.suite} | {r.case} | {r.measured} | {r.bound} | {verdict} |")
    return "\n".join(lines) + "\n"
