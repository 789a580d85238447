"""Running `vkvol-runner render`: follow its JSON-lines events with a progress bar, collect the
result, and turn a failure into a RunnerError with the runner's own words."""

from __future__ import annotations

import json
import subprocess
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from .locate import RunnerNotFoundError, find_runner

__all__ = ["RenderResult", "RunnerError", "images_in", "render_command", "run_render"]


class RunnerError(Exception):
    """The runner exited with a non-zero status (or broke its output protocol)."""

    def __init__(self, message: str, exit_code: int, stderr: str) -> None:
        super().__init__(message)
        self.exit_code = exit_code
        self.stderr = stderr


@dataclass
class RenderResult:
    out_dir: Path
    manifest_path: Path
    manifest: dict[str, Any]
    events: list[dict[str, Any]] = field(default_factory=list)
    stderr: str = ""


def render_command(
    runner: Path,
    job_path: Path,
    out_dir: Path,
    *,
    validation: bool,
    device: str | None,
    repeat: int = 1,
    warm_up: bool = False,
) -> list[str]:
    command = [str(runner), "render", str(job_path), "--out", str(out_dir)]
    if validation:
        command.append("--validation")
    if device is not None:
        command += ["--device", device]
    if repeat != 1:
        command += ["--repeat", str(repeat)]
    if warm_up:
        command.append("--warm-up")
    return command


def _drain(stream: IO[str], into: list[str]) -> None:
    for line in stream:
        into.append(line)


def _exit_code(returncode: int) -> int:
    # A signal (negative returncode) is reported the way shells do: 128 + signal number.
    return 128 - returncode if returncode < 0 else returncode


def run_render(
    job_path: Path,
    out_dir: Path,
    *,
    validation: bool = False,
    device: str | None = None,
    runner: Path | None = None,
    console: Console | None = None,
    repeat: int = 1,
    warm_up: bool = False,
    on_event: Callable[[dict[str, Any]], None] | None = None,
) -> RenderResult:
    """Run `vkvol-runner render JOB --out DIR`, with a progress bar (and its ETA) on stderr.

    `repeat` and `warm_up` are the runner's `--repeat N` and `--warm-up`; `on_event` sees each
    JSON event as it arrives (a sweep records each image as soon as it is written). Raises
    RunnerError with the runner's stderr and exit code when it fails.
    """
    runner = find_runner() if runner is None else runner
    console = Console(stderr=True) if console is None else console
    job = json.loads(job_path.read_text(encoding="utf-8"))
    image_count = len(job.get("images", []))
    command = render_command(
        runner,
        job_path,
        out_dir,
        validation=validation,
        device=device,
        repeat=repeat,
        warm_up=warm_up,
    )

    events: list[dict[str, Any]] = []
    stray: list[str] = []
    seen: set[str] = set()
    stderr_lines: list[str] = []
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        # Off when stderr is a file or a pipe: a log wants no redraws and no stray blank line.
        disable=not console.is_terminal,
    )
    try:
        process = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            encoding="utf-8",
            errors="replace",
            bufsize=1,
        )
    except OSError as error:
        raise RunnerNotFoundError(f"cannot start the runner {runner}: {error}") from None
    assert process.stdout is not None and process.stderr is not None
    # stderr is drained by a thread so that a chatty runner never blocks on a full pipe.
    drain = threading.Thread(target=_drain, args=(process.stderr, stderr_lines), daemon=True)
    drain.start()
    try:
        with progress:
            task = progress.add_task("starting", total=image_count or None)
            for line in process.stdout:
                text = line.strip()
                if not text:
                    continue
                try:
                    event = json.loads(text)
                except json.JSONDecodeError:
                    stray.append(text)
                    continue
                if not isinstance(event, dict):
                    stray.append(text)
                    continue
                events.append(event)
                _show(progress, task, event, seen)
                if on_event is not None:
                    on_event(event)
        returncode = process.wait()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        drain.join(timeout=5)
        process.stdout.close()
        process.stderr.close()

    stderr = "".join(stderr_lines)
    code = _exit_code(returncode)
    if code != 0:
        raise RunnerError(f"vkvol-runner failed with exit code {code}", code, stderr)
    done = next((e for e in reversed(events) if e.get("event") == "done"), None)
    if done is None:
        detail = f"; its stdout had: {stray[-1]}" if stray else ""
        raise RunnerError(f"vkvol-runner exited 0 without a 'done' event{detail}", 1, stderr)
    manifest_path, manifest = _read_manifest(done.get("manifest"), out_dir, stderr)
    return RenderResult(out_dir, manifest_path, manifest, events, stderr)


def _show(progress: Progress, task: TaskID, event: dict[str, Any], seen: set[str]) -> None:
    kind = event.get("event")
    if kind == "start":
        progress.update(task, description="rendering" if "compiled" in seen else "compiling")
    elif kind == "compiled":
        progress.update(task, description="rendering")
    elif kind == "image":
        total = event.get("images")
        if isinstance(total, int) and total > 0:
            progress.update(task, total=total)
        progress.update(task, description=f"rendered {event.get('name', '')}", advance=1)
    elif kind == "done":
        progress.update(task, description="done")
    if isinstance(kind, str):
        seen.add(kind)


def _read_manifest(reference: Any, out_dir: Path, stderr: str) -> tuple[Path, dict[str, Any]]:
    """The `done` event's manifest: a path (absolute or relative to DIR), or the object itself."""
    path = out_dir / "manifest.json"
    if isinstance(reference, str):
        candidate = Path(reference)
        path = candidate if candidate.is_absolute() else out_dir / candidate
        if not path.exists() and candidate.exists():
            path = candidate
    if isinstance(reference, dict):
        return path, reference
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise RunnerError(f"cannot read the runner's manifest {path}: {error}", 1, stderr) from None
    if not isinstance(manifest, dict):
        raise RunnerError(f"the runner's manifest {path} is not a JSON object", 1, stderr)
    return path, manifest


def images_in(manifest: dict[str, Any]) -> Sequence[dict[str, Any]]:
    images = manifest.get("images", [])
    return [image for image in images if isinstance(image, dict)]
