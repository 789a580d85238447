"""`vkvol sweep`: render every point not rendered yet in one runner process, score every point
against its reference after the renders, and write the report and the manifest.

The output folder holds:
- `points/NAME.exr`, `.png` and `.json`: one image per point and its record (timings, errors),
  written as each image arrives, so an interrupted sweep keeps what it rendered;
- `references/KEY.exr` and `.json`: the reference images, cached by what they depend on;
- `assets/`: baked assets shared by the points;
- `manifest.json`, `results.csv`, `report.md`, `report.html`, `pareto.png`, `contact.png` and
  for sweeps over `volume.time` a flipbook atlas (`vkvol.report`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..files import LockHeld, exclusive_lock, read_rgba, write_json
from ..job.build import write_job
from ..job.manifest import Event, FailedEvent, ImageEvent, PipelineEntry, StartEvent
from ..job.stage import Stager
from ..metrics import compare
from ..report import PointResult, SweepSummary, recommendation_text, write_report
from ..runner import chosen_device, find_runner, run_render
from ..runner.process import EXIT_IMAGES_FAILED
from .config import POINTS_DIR, SweepConfig
from .expand import SweepPoint, expand
from .manifest import sweep_manifest
from .merge import merge_jobs
from .pareto import cheapest_within, pareto_front
from .plan import Planned, plan
from .records import (
    PointErrors,
    PointRecord,
    load_records,
    record_from_event,
    remove_leftovers,
    write_record,
)
from .references import Reference, make_references, reference_method

__all__ = [
    "SweepBusy",
    "SweepFailed",
    "SweepInterrupted",
    "SweepOutcome",
    "run_sweep",
]


# Planning takes a few milliseconds a point (the job built and hashed): from this many points on,
# a sweep says it is planning rather than stay silent for seconds.
PLANNING_NOTICE_POINTS = 1000


class SweepInterrupted(Exception):
    """Ctrl-C (or SIGTERM) stopped the sweep; what was rendered is kept."""

    def __init__(self, message: str, exit_code: int = 130) -> None:
        super().__init__(message)
        self.exit_code = exit_code  # 130 for SIGINT, 128 + N for a signal SystemExit reports


class SweepFailed(Exception):
    """Every point of the sweep failed alone (the runner refused or cut each); nothing to score."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


class SweepBusy(OSError):
    """Another sweep is writing into the same output folder."""


@dataclass
class SweepOutcome:
    summary: SweepSummary | None  # None when interrupted
    manifest_path: Path
    files: dict[str, Any]
    rendered: int  # points rendered by this run
    reused: int  # points an earlier run had rendered
    recommendation: str = ""
    # One line per point whose image has NaN or infinite pixels or refused samples.
    not_finite: list[str] = field(default_factory=list)
    # One line per point that failed alone (its loops cut short), with the runner's reason.
    failed: list[str] = field(default_factory=list)


def run_sweep(config: SweepConfig, say: Callable[[str], None] = print) -> SweepOutcome:
    """Expand, render what is not rendered yet, score, and report. Raises SceneError (bad
    sweep), RunnerError (the runner failed, or --device names no device; the points it rendered
    are kept), SweepInterrupted (Ctrl-C; likewise) and SweepBusy (another sweep holds the output
    folder). A bad sweep or device is refused before the output folder is made."""
    skipped: list[str] = []
    points = expand(
        config.scene_path, config.params, config.zip, config.overrides, skipped, config.max_points
    )
    for point in points:  # a reference the scene cannot have is named before anything renders
        reference_method(point.scene, config.reference)
    runner = find_runner()
    # Keys name the device itself, not the selector: "lavapipe", "llvmpipe", "0" and the
    # default are one device (its index is left out: it moves when a device is added).
    chosen = chosen_device(config.device, runner)
    device = " | ".join(str(chosen.get(k, "")) for k in ("name", "type", "driver_info"))
    for line in skipped:
        say(f"vkvol: skipped {line}")
    config.out.mkdir(parents=True, exist_ok=True)
    # One writer at a time per folder (a sweep, a render, a bake: each locks the folder itself);
    # the lock goes with the process, however it ends.
    with contextlib.ExitStack() as held:
        try:
            held.enter_context(exclusive_lock(config.out, wait=False))
        except LockHeld:
            raise SweepBusy(
                f"another vkvol process is writing into {config.out} (a sweep or a render "
                "holds its lock); wait for it, or sweep into another folder"
            ) from None
        return _Sweep(config, say, points, skipped, runner, device).run()


@dataclass
class _Sweep:
    """One run of a sweep into its (locked) output folder."""

    config: SweepConfig
    say: Callable[[str], None]
    points: list[SweepPoint]
    skipped: list[str]
    runner: Path
    device: str
    planned: list[Planned] = field(default_factory=list)
    records: dict[str, PointRecord] = field(default_factory=dict)
    built: list[PipelineEntry] = field(default_factory=list)  # this run's runner pipelines
    rendered: int = 0
    failed: dict[str, str] = field(default_factory=dict)  # point key -> why it failed alone
    scoring: bool = False  # the renders are over: making the references and the report

    def __post_init__(self) -> None:
        self.stager = Stager(self.config.out)

    @property
    def points_dir(self) -> Path:
        return self.config.out / POINTS_DIR

    @property
    def manifest_path(self) -> Path:
        return self.config.out / "manifest.json"

    def run(self) -> SweepOutcome:
        self.points_dir.mkdir(parents=True, exist_ok=True)
        remove_leftovers(self.config.out)
        if len(self.points) >= PLANNING_NOTICE_POINTS:  # seconds of work before the first line
            self.say(f"vkvol: planning {len(self.points)} points (each point's job and key) ...")
        self.planned = plan(self.points, self.config, self.runner, self.stager, self.device)
        self.records = load_records(self.points_dir)
        todo = [p for p in self.planned if p.key not in self.records]
        reused = len(self.planned) - len(todo)
        swept = ", ".join(p.key for p in self.config.params)
        self.say(
            f"vkvol: sweep of {len(self.planned)} point(s) over {swept}; {reused} already "
            f"rendered, {len(todo)} to render"
        )
        try:
            if todo:
                self._render(todo)
            summary, files = self._report({p.key for p in todo})
        except (KeyboardInterrupt, SystemExit) as stop:
            self._write_manifest(False)
            code = stop.code if isinstance(stop, SystemExit) and isinstance(stop.code, int) else 130
            raise SweepInterrupted(self._where_it_stopped(), code) from stop
        except BaseException:
            # The runner failed, or scoring or the report did: the manifest says what there is.
            self._write_manifest(False)
            raise
        return SweepOutcome(
            summary,
            self.manifest_path,
            files,
            self.rendered,
            reused,
            recommendation_text(summary),
            self._not_finite(),
            list(self.failed.values()),
        )

    def _not_finite(self) -> list[str]:
        kept = [item for item in self.planned if item.key in self.records]
        images = [(item.name, self.records[item.key].image) for item in kept]
        return [f"point {name}: {i.not_finite()}" for name, i in images if i.not_finite()]

    def _render(self, todo: list[Planned]) -> None:
        """Every point not rendered yet, in one runner process; each record is written as soon
        as the runner reports its image."""
        by_name = {p.name: p for p in todo}
        device = ("", "")

        def record(event: Event) -> None:
            nonlocal device
            if isinstance(event, StartEvent):
                device = (event.device, event.driver)
            elif isinstance(event, ImageEvent) and event.name in by_name:
                item = by_name[event.name]
                entry = record_from_event(event, item, device, self.points_dir)
                write_record(self.points_dir, entry)
                self.records[item.key] = entry
                self.rendered += 1
            elif isinstance(event, FailedEvent) and event.name in by_name:
                item = by_name[event.name]
                values = ", ".join(f"{k}={v}" for k, v in item.point.values.items())
                self.failed[item.key] = f"point {event.name} ({values}): {event.message}"
                self.say(f"vkvol: failed {self.failed[item.key]}")

        job_path = write_job(merge_jobs([p.job for p in todo]), self.config.out)
        result = run_render(
            job_path,
            self.points_dir,
            validation=self.config.validation,
            device=self.config.device,
            repeat=self.config.repeat,
            warm_up=self.config.warm_up,
            on_event=record,
            names=self.stager.original_names,
            timeout=self.config.timeout,
            partial=True,
        )
        self.built = list(result.manifest.pipelines)

    def _where_it_stopped(self) -> str:
        """What an interrupted sweep keeps, and what running it again does."""
        done, total = len(self.records), len(self.planned)
        if not self.scoring:
            return (
                f"interrupted: {done} of {total} points are rendered (in "
                f"{self.points_dir}); run the same command again to render the rest"
            )
        return (
            f"interrupted while making the references: {done} of {total} points are rendered (in "
            f"{self.points_dir}) and the references finished so far are kept (in "
            f"{self.config.references}; an fp64 one that was cut resumes at its last step "
            "doubling); run the same command again to finish the references and the report"
        )

    def _report(self, rendered_now: set[str]) -> tuple[SweepSummary, dict[str, Any]]:
        """Score every point after the renders (on lavapipe scoring would compete with them for
        the CPU), then write the report and the complete manifest."""
        self.scoring = True
        scored = [item for item in self.planned if item.key not in self.failed]
        if not scored:
            raise SweepFailed(
                "every point failed:\n" + "\n".join(self.failed.values()), EXIT_IMAGES_FAILED
            )
        references = make_references(
            scored, self.config, self.runner, self.stager, self.device, self.say
        )
        results = [self._score(item, references[item.key], rendered_now) for item in scored]
        summary = self._summary(results, references)
        files = write_report(self.config.out, summary)
        self._write_manifest(True, self._summary_fields(summary, results, references, files))
        return summary, files

    def _score(self, item: Planned, reference: Reference, rendered_now: set[str]) -> PointResult:
        """The point's errors against its reference (kept in its record, computed again only
        when the reference changed)."""
        record = self.records[item.key]
        if record.errors is None or record.errors.reference != reference.key:
            measured = compare(reference.image, read_rgba(self.config.out / record.exr), "hdr")
            record.errors = PointErrors.of(reference.key, measured)
            write_record(self.points_dir, record)
        image, errors = record.image, record.errors
        return PointResult(
            index=record.index,
            name=record.name,
            values=record.values,
            series=record.series,
            technique=image.technique,
            gpu_ms=image.gpu_ms,
            gpu_ms_runs=image.gpu_ms_runs,
            cpu_ms=image.cpu_ms,
            samples=image.samples,
            samples_per_second=image.samples_per_second,
            rmse=errors.rmse,
            max_abs=errors.max_abs,
            flip=errors.flip,
            exr=record.exr,
            png=record.png,
            shader_hash=image.shader_hash,
            key=record.key,
            resumed=item.key not in rendered_now,
        )

    def _summary(
        self, results: list[PointResult], references: dict[str, Reference]
    ) -> SweepSummary:
        config = self.config
        rows = [{"gpu_ms": r.gpu_ms, "error": getattr(r, config.budget_metric)} for r in results]
        first = self.records[results[0].key]
        methods = sorted({r.how for r in references.values()})
        return SweepSummary(
            scene=str(config.scene_path),
            device=first.device,
            driver=first.driver,
            params=[p.key for p in config.params],
            zip=config.zip,
            repeat=config.repeat,
            budget_metric=config.budget_metric,
            budget=config.budget,
            reference=methods[0]
            if len(methods) == 1
            else f"{len(methods)} references: " + "; ".join(methods),
            reference_exr=next(iter(references.values())).exr if len(references) else None,
            points=results,
            skipped=self.skipped,
            failed=list(self.failed.values()),
            pareto=pareto_front(rows, time="gpu_ms", error="error"),
            recommended=cheapest_within(rows, config.budget, time="gpu_ms", error="error"),
        )

    def _summary_fields(
        self,
        summary: SweepSummary,
        results: list[PointResult],
        references: dict[str, Reference],
        files: dict[str, Any],
    ) -> dict[str, Any]:
        """What a complete sweep's manifest adds: devices, references, front, recommendation."""
        devices = sorted({self.records[r.key].device for r in results})
        if len(devices) > 1:
            self.say(f"vkvol: warning: the points were rendered on different devices: {devices}")
        best = summary.recommended
        return {
            "device": summary.device,
            "driver": summary.driver,
            "devices": devices,
            "references": {r.key: {"how": r.how, "exr": r.exr} for r in references.values()},
            "pareto": [results[i].name for i in summary.pareto],
            "recommended": results[best].name if best is not None else None,
            "recommendation": recommendation_text(summary),
            "report": _report_entry(files),
        }

    def _write_manifest(self, complete: bool, extra: dict[str, Any] | None = None) -> None:
        manifest = sweep_manifest(
            self.config,
            self.planned,
            self.records,
            self.skipped,
            list(self.failed.values()),
            complete=complete,
            built=self.built,
            rendered=self.rendered,
            extra=extra,
        )
        write_json(self.manifest_path, manifest)


def _report_entry(files: dict[str, Any]) -> dict[str, Any]:
    """The report's files for the manifest: paths as text, the pictures not drawn left out
    but named under left_out with why."""
    entry: dict[str, Any] = {}
    for key, value in files.items():
        if key == "left_out":
            if value:
                entry[key] = dict(value)
        elif isinstance(value, Path):
            entry[key] = str(value)
        elif value is not None:
            entry[key] = [str(x) for x in value]
    return entry
