"""Running a test case: its images rendered in one runner process under a watchdog, the SPIR-V
of its pipelines held to its budget (and compared with the last run's), each image compared
with its golden reference, and, when asked, rendered again (twice, and at another lavapipe
thread count) to prove the result does not change.

A case's verdict is one of pass, fail (a compile error, a validation message, an image over a
tolerance, a budget exceeded, a difference between renders), timeout (a render past
`--timeout`, or the runner killed by the watchdog a few seconds after it) and crash (the runner
ended by a signal). With `out`, a failing case leaves its render, its reference and an error
heatmap per failing image in `out/cases/ID/` for the review page."""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict

from ..bake import BakeError
from ..files import copy_file, read_rgba, write_json
from ..job.build import ASSETS_DIR, build_job, write_job
from ..job.manifest import Manifest
from ..job.model import Job
from ..job.stage import StageError, Stager
from ..metrics import flip_map, write_error_png, write_preview_png
from ..optional import missing
from ..runner import RunnerError, RunnerKilled, RunnerNotFoundError, run_render
from ..runner.process import EXIT_TIMEOUT, failure_message
from ..scene import SceneError
from ..sweep.merge import merge_jobs
from .cases import Case, driver_key, finite_or_none, reference_for
from .results import Place, places_in

__all__ = [
    "WATCHDOG_GRACE_S",
    "CaseOptions",
    "CaseResult",
    "ImageVerdict",
    "PipelineSize",
    "load_history",
    "run_case",
    "save_history",
]

CaseStatus = Literal["pass", "fail", "timeout", "crash", "skip"]
# The runner's own --timeout stops a render that runs long; past it by this many seconds of wall
# time (a compile that hangs, a driver that does not return) the watchdog kills the process.
WATCHDOG_GRACE_S = 4.0
_ERROR_LINE = re.compile(r"^vkvol-runner: error: ", re.MULTILINE)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ImageVerdict(_Model):
    """One image of a case against its golden reference."""

    name: str
    status: Literal["pass", "fail"]
    reference: str | None  # the golden it was compared with (or written to)
    problems: list[str]
    mean_flip: float | None = None
    over_share: float | None = None  # the share of pixels whose FLIP is over pixel_flip
    max_abs: float | None = None
    nonfinite: int = 0
    files: dict[str, str] = {}  # render, reference, heatmap PNGs for the review page


class PipelineSize(_Model):
    """One pipeline's SPIR-V, with the last run's figures for the same permutation."""

    technique: str
    defines: dict[str, str]
    spirv_bytes: int
    instructions: int
    previous_spirv_bytes: int | None = None
    previous_instructions: int | None = None

    def change(self) -> str:
        """`+120 bytes, -3 instructions since the last run`, or that there was none."""
        if self.previous_spirv_bytes is None or self.previous_instructions is None:
            return "no earlier run recorded"
        bytes_delta = self.spirv_bytes - self.previous_spirv_bytes
        instructions_delta = self.instructions - self.previous_instructions
        return f"{bytes_delta:+d} bytes, {instructions_delta:+d} instructions since the last run"


class CaseResult(_Model):
    """A case's verdict, as the reports write it."""

    case: str  # the case's folder
    description: str
    status: CaseStatus
    message: str
    driver: str | None
    seconds: float
    images: list[ImageVerdict]
    pipelines: list[PipelineSize]
    updated: list[str]  # the references --update-goldens wrote

    @property
    def label(self) -> str:
        return self.case

    @property
    def stage(self) -> str:
        return "case"

    @property
    def file(self) -> str:
        return str(Path(self.case) / "case.toml")

    def places(self) -> list[Place]:
        """Each line of the message that names a file and line there (a compile error in the
        case's GLSL), every other line at the case's case.toml."""
        found = []
        for text in self.message.splitlines():
            named = places_in(text, self.file) if text.strip() else []
            found += named
        return found


@dataclass
class CaseOptions:
    out: Path | None = None  # the review folder: failing cases' images, index.html
    update_goldens: bool = False
    timeout: float = 60.0  # the runner's --timeout: the longest one render may take
    repeat_determinism: bool = False
    device: str | None = None
    validation: bool = True
    runner: Path | None = None
    history: dict[str, dict[str, int]] = field(default_factory=dict)  # the last run's sizes


def case_id(folder: Path) -> str:
    """The case's folder as one file name (for `out/cases/ID`)."""
    try:
        text = str(folder.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        text = str(folder.resolve()).lstrip("/")
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text) or "case"


def load_history(path: Path | None) -> dict[str, dict[str, int]]:
    """The last run's SPIR-V sizes (empty when none was recorded, or it cannot be read)."""
    if path is None:
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def save_history(path: Path, history: dict[str, dict[str, int]]) -> None:
    write_json(path, history)


def _history_key(case: Case, size: PipelineSize) -> str:
    defines = ",".join(f"{k}={v}" for k, v in sorted(size.defines.items()))
    return f"{case.folder.resolve()}|{size.technique}|{defines}"


def _runner_message(problem: RunnerError, names: Stager) -> str:
    """The runner's error lines (its stderr's `vkvol-runner: error: ...`), else its reason."""
    stderr = names.original_names(problem.stderr)
    found = _ERROR_LINE.split(stderr)
    lines = [part.strip() for part in found[1:] if part.strip()]
    return "\n".join(lines) if lines else f"{problem}\n{stderr.strip()}".strip()


def _status_of(problem: RunnerError) -> CaseStatus:
    if isinstance(problem, RunnerKilled) or problem.exit_code == EXIT_TIMEOUT:
        return "timeout"
    # Ended by a signal (128 + its number): failure_message says which and what it was doing.
    return "crash" if problem.exit_code > 128 else "fail"


def _job(case: Case, stager: Stager, work: Path) -> Job:
    jobs = [
        build_job(
            image.scene,
            image.name,
            stager,
            origin=str(case.scene_path),
            assets_dir=work / ASSETS_DIR,
        )  # fmt: skip
        for image in case.images
    ]
    return jobs[0] if len(jobs) == 1 else merge_jobs(jobs)


def _render(
    job_path: Path, out: Path, options: CaseOptions, stager: Stager, env: dict[str, str] | None
) -> Manifest:
    return run_render(
        job_path,
        out,
        validation=options.validation,
        device=options.device,
        runner=options.runner,
        progress=False,
        names=stager.original_names,
        timeout=options.timeout,
        kill_after=options.timeout + WATCHDOG_GRACE_S,
        env=env,
    ).manifest


def _sizes(case: Case, manifest: Manifest, options: CaseOptions) -> list[PipelineSize]:
    sizes = []
    for pipeline in manifest.pipelines:
        first = next(
            i
            for i in manifest.images
            if i.shader_hash == pipeline.shader and i.technique == pipeline.technique
        )
        size = PipelineSize(
            technique=pipeline.technique,
            defines=first.defines,
            spirv_bytes=pipeline.spirv_bytes,
            instructions=pipeline.instructions,
        )
        previous = options.history.get(_history_key(case, size))
        if previous is not None:
            size.previous_spirv_bytes = previous.get("spirv_bytes")
            size.previous_instructions = previous.get("instructions")
        options.history[_history_key(case, size)] = {
            "spirv_bytes": size.spirv_bytes,
            "instructions": size.instructions,
        }
        sizes.append(size)
    return sizes


def _budget_problems(case: Case, sizes: Sequence[PipelineSize]) -> list[str]:
    budget = case.config.budget
    problems = []
    for size in sizes:
        which = f"the {size.technique} pipeline"
        if budget.spirv_bytes is not None and size.spirv_bytes > budget.spirv_bytes:
            problems.append(
                f"budget: {which} takes {size.spirv_bytes} bytes of SPIR-V, over the case's "
                f"budget.spirv_bytes = {budget.spirv_bytes} ({size.change()})"
            )
        if budget.instructions is not None and size.instructions > budget.instructions:
            problems.append(
                f"budget: {which} has {size.instructions} SPIR-V instructions, over the case's "
                f"budget.instructions = {budget.instructions} ({size.change()})"
            )
    return problems


def _same(first: np.ndarray, second: np.ndarray) -> tuple[int, float]:
    """How many pixels differ in any bit, and the largest finite difference."""
    a = first.view(np.uint32).reshape(first.shape)
    b = second.view(np.uint32).reshape(second.shape)
    differ = (a != b).any(axis=-1)
    finite = np.isfinite(first) & np.isfinite(second)
    largest = float(np.max(np.abs(np.where(finite, first - second, 0.0)), initial=0.0))
    return int(differ.sum()), largest


def _determinism(
    case: Case,
    job_path: Path,
    work: Path,
    manifest: Manifest,
    options: CaseOptions,
    stager: Stager,
) -> list[str]:
    """Render the job again, and again at another lavapipe thread count (LP_NUM_THREADS; on
    another driver only again): the differences from the first render, as problems."""
    runs: list[tuple[str, dict[str, str] | None]] = [("a second render", None)]
    if driver_key(manifest.device.driver_name) == "lavapipe":
        threads = os.environ.get("LP_NUM_THREADS")
        default = int(threads) if threads and threads.isdigit() else (os.cpu_count() or 1)
        other = 1 if default > 1 else 2
        runs.append((f"a render with {other} lavapipe thread(s), not {default}",
                     {"LP_NUM_THREADS": str(other)}))  # fmt: skip
    problems = []
    firsts = [read_rgba(work / "render" / image.exr) for image in manifest.images]
    for index, (what, env) in enumerate(runs):
        again = _render(job_path, work / f"again-{index}", options, stager, env)
        for first, base, second in zip(manifest.images, firsts, again.images, strict=True):
            other_image = read_rgba(work / f"again-{index}" / second.exr)
            pixels, largest = _same(base, other_image)
            if pixels:
                problems.append(
                    f"determinism: {first.name} differs in {what}: {pixels} pixel(s), the "
                    f"largest difference {largest:.3g}"
                )
    return problems


def _compare_image(
    case: Case,
    name: str,
    render: np.ndarray,
    nonfinite: int,
    driver: str,
    options: CaseOptions,
    review: Path | None,
) -> ImageVerdict:
    """The image against its golden (or, with --update-goldens, the golden it replaces)."""
    tolerance = case.config.tolerance
    reference = reference_for(case, name, driver)
    problems = []
    if nonfinite > tolerance.nonfinite:
        problems.append(
            f"{name}: {nonfinite} pixel(s) NaN or infinite (tolerance.nonfinite = "
            f"{tolerance.nonfinite})"
        )
    if options.update_goldens:
        target = reference
        if target is None:
            variant = "" if driver == "lavapipe" else f".{driver}"
            target = case.ref_dir / f"{name}{variant}.exr"
        if problems:
            problems[-1] += f": not written as the golden {target}"
            return ImageVerdict(
                name=name, status="fail", reference=None, problems=problems, nonfinite=nonfinite
            )
        return ImageVerdict(name=name, status="pass", reference=str(target), problems=[])
    if reference is None:
        problems.append(
            f"{name}: no golden reference (ref/{name}.{driver}.exr or ref/{name}.exr in "
            f"{case.folder}); make it with --update-goldens"
        )
        return ImageVerdict(
            name=name, status="fail", reference=None, problems=problems, nonfinite=nonfinite
        )
    golden = read_rgba(reference)
    if golden.shape != render.shape:
        problems.append(
            f"{name}: the render is {render.shape[1]}x{render.shape[0]}, its reference "
            f"{reference.name} {golden.shape[1]}x{golden.shape[0]}"
        )
        return ImageVerdict(
            name=name, status="fail", reference=str(reference), problems=problems,
            nonfinite=nonfinite,
        )  # fmt: skip
    error = flip_map(golden, render)
    mean_flip = float(error.mean())
    over_share = float((error > tolerance.pixel_flip).mean())
    finite = np.nan_to_num(render[..., :3], nan=0.0, posinf=0.0, neginf=0.0)
    max_abs = float(np.max(np.abs(finite.astype(np.float64) - golden[..., :3])))
    if mean_flip > tolerance.mean_flip:
        problems.append(
            f"{name}: mean FLIP {mean_flip:.4g} against {reference.name}, over "
            f"tolerance.mean_flip = {tolerance.mean_flip:g}"
        )
    if over_share > tolerance.over_share:
        problems.append(
            f"{name}: {over_share:.3%} of pixels have FLIP over {tolerance.pixel_flip:g}, over "
            f"tolerance.over_share = {tolerance.over_share:g}"
        )
    if max_abs > tolerance.max_abs:
        problems.append(
            f"{name}: the largest difference is {max_abs:.4g}, over tolerance.max_abs = "
            f"{tolerance.max_abs:g}"
        )
    verdict = ImageVerdict(
        name=name,
        status="fail" if problems else "pass",
        reference=str(reference),
        problems=problems,
        mean_flip=finite_or_none(mean_flip),
        over_share=over_share,
        max_abs=finite_or_none(max_abs),
        nonfinite=nonfinite,
    )
    if problems and review is not None and missing("PIL"):
        # The bundle leaves Pillow out: the verdict stands, without its pictures.
        verdict.problems.append(f"{name}: review pictures not written: pillow not installed here")
    elif problems and review is not None:
        bad = ~np.isfinite(render[..., :3]).all(axis=-1)
        files = {
            "render": write_preview_png(render, review / f"{name}.render.png"),
            "reference": write_preview_png(golden, review / f"{name}.reference.png"),
            "heatmap": write_error_png(error, review / f"{name}.heatmap.png", 1.0, bad),
        }
        verdict.files = {kind: path.name for kind, path in files.items()}
    return verdict


def run_case(case: Case, options: CaseOptions) -> CaseResult:
    """Render, measure and compare one case (see the module's docstring)."""
    started = time.monotonic()
    review = options.out / "cases" / case_id(case.folder) if options.out is not None else None
    work = review if review is not None else Path(tempfile.mkdtemp(prefix="vkvol-case-"))
    result = CaseResult(
        case=str(case.folder),
        description=case.config.description,
        status="pass",
        message="",
        driver=None,
        seconds=0.0,
        images=[],
        pipelines=[],
        updated=[],
    )
    try:
        _run(case, options, work, result)
    finally:
        result.seconds = round(time.monotonic() - started, 3)
        if review is None or result.status == "pass":
            shutil.rmtree(work, ignore_errors=True)
    return result


def _run(case: Case, options: CaseOptions, work: Path, result: CaseResult) -> None:
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    stager = Stager(work)
    try:
        job_path = write_job(_job(case, stager, work), work)
    except (SceneError, BakeError) as problem:
        result.status, result.message = "fail", "\n".join(_problems(problem))
        return
    except (StageError, OSError) as problem:
        result.status, result.message = "fail", f"cannot prepare the case's job: {problem}"
        return
    try:
        manifest = _render(job_path, work / "render", options, stager, None)
    except RunnerNotFoundError:
        raise
    except RunnerError as problem:
        result.status = _status_of(problem)
        text = _runner_message(problem, stager)
        if result.status == "timeout" and isinstance(problem, RunnerKilled):
            text = f"{problem} (--timeout {options.timeout:g} s, plus {WATCHDOG_GRACE_S:g} s)"
        elif result.status == "crash":
            text = failure_message(problem.exit_code, [])
        result.message = text
        return
    driver = driver_key(manifest.device.driver_name)
    result.driver = driver
    result.pipelines = _sizes(case, manifest, options)
    problems = _budget_problems(case, result.pipelines)
    review = work if options.out is not None else None
    for image in manifest.images:
        exr = work / "render" / image.exr
        render = read_rgba(exr)
        verdict = _compare_image(
            case, image.name, render, image.nonfinite_pixels, driver, options, review
        )
        if options.update_goldens and verdict.status == "pass" and verdict.reference:
            copy_file(exr, Path(verdict.reference))
            result.updated.append(verdict.reference)
        result.images.append(verdict)
        problems += verdict.problems
    if options.repeat_determinism:
        problems += _determinism(case, job_path, work, manifest, options, stager)
    if problems:
        result.status, result.message = "fail", "\n".join(problems)


def _problems(problem: Any) -> list[str]:
    found = getattr(problem, "problems", None)
    return list(found) if found else [str(problem)]
