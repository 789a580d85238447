"""Running `vkvol-runner render`: follow its JSON-lines events (`vkvol.job.manifest`) with a
progress bar, read its manifest through the one model of it, and turn a failure into a
RunnerError with the runner's own words. The runner may run under a memory limit
(RLIMIT_DATA, set by util-linux's `prlimit`), and a run that went over it is told apart."""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING

from pydantic import ValidationError

from ..interface import interface
from ..job.manifest import (
    DoneEvent,
    Event,
    FailedEvent,
    ImageEvent,
    Manifest,
    StartEvent,
    parse_event,
)
from .locate import RunnerNotFoundError, find_runner

if TYPE_CHECKING:
    from rich.progress import Progress, TaskID

__all__ = [
    "DEFAULT_TIMEOUT_S",
    "MAX_TIMEOUT_S",
    "RenderResult",
    "RunnerError",
    "RunnerKilled",
    "RunnerOutOfMemory",
    "RunnerStopped",
    "render_command",
    "run_render",
]

# The runner's --timeout, from the interface header.
DEFAULT_TIMEOUT_S = float(interface().define("VKVOL_DEFAULT_TIMEOUT_S"))
MAX_TIMEOUT_S = float(interface().define("VKVOL_MAX_TIMEOUT_S"))


class RunnerError(Exception):
    """The runner exited with a non-zero status (or broke its output protocol)."""

    def __init__(self, message: str, exit_code: int, stderr: str) -> None:
        super().__init__(message)
        self.exit_code = exit_code
        self.stderr = stderr


class RunnerStopped(RunnerError):
    """The runner was stopped because its caller asked (`stop` was set): a canceled job."""


class RunnerKilled(RunnerError):
    """The runner ran past the wall-clock limit its caller set (`kill_after`) and was killed:
    a shader that never finishes, whatever the runner's own --timeout could see."""


class RunnerOutOfMemory(RunnerError):
    """The runner went over the memory limit its caller set (`memory_limit`, in bytes): it
    failed, crashed or hung because an allocation was refused."""

    def __init__(self, message: str, exit_code: int, stderr: str, limit: int) -> None:
        super().__init__(message, exit_code, stderr)
        self.limit = limit


@dataclass
class RenderResult:
    out_dir: Path
    manifest_path: Path
    manifest: Manifest
    events: list[Event] = field(default_factory=list)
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
    timeout: float | None = None,
) -> list[str]:
    command = [str(runner), "render", str(job_path), "--out", str(out_dir)]
    if timeout is not None:
        command += ["--timeout", repr(timeout)]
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


def exit_code(returncode: int) -> int:
    """A signal (negative returncode) reported the way shells do: 128 + signal number."""
    return 128 - returncode if returncode < 0 else returncode


class _NoProgress:
    """The progress bar where there is no terminal to draw it on (rich's would be disabled):
    it costs the render no import of rich."""

    def __enter__(self) -> _NoProgress:
        return self

    def __exit__(self, *_: object) -> None:
        return None

    def add_task(self, description: str, total: float | None = None) -> int:
        return 0

    def update(self, task: int, **changes: object) -> None:
        return None


def _progress(show: bool) -> Progress | _NoProgress:
    """Off when not asked for, when stderr is a file or a pipe (a log wants no redraws and no
    stray blank line) and where rich is not installed (the bundle leaves it out)."""
    if not show or not sys.stderr.isatty() or importlib.util.find_spec("rich") is None:
        return _NoProgress()
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    console = Console(stderr=True)
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,  # rich's own judgement of the terminal as well
    )


MIB = 2**20

# The memory limit is RLIMIT_DATA, not RLIMIT_AS. Measured on lavapipe (Mesa 22.3, LLVM 15, two
# llvmpipe threads), a 64 x 64 render peaks at 1363 MiB of address space (VmPeak) but 210 MiB of
# private writable memory (VmData) and 217 MiB resident (VmHWM); a 4096 x 4096 one at 2649, 1496
# and 1504 MiB. The other ~1.1 GiB of address space is code and reservations that are never
# touched, and it grows with the threads (1907 MiB at 16), so an address-space limit low enough
# to matter stops small renders. RLIMIT_DATA bounds the private writable mappings (Linux >= 4.7,
# mm->data_vm, shown as VmData), which follow what a render uses; it counts each thread's stack
# too (about 16 MiB per llvmpipe thread, so a limit must allow for the cores).
#
# What the runner and its libraries say when the limit refuses an allocation, as seen on
# lavapipe: Vulkan's out-of-memory results (lavapipe's device memory is host memory; on a GPU
# with memory of its own, ErrorOutOfDeviceMemory under a limit is counted too), std::bad_alloc,
# OpenImageIO's and LLVM's "unable to allocate", strerror(ENOMEM), the dynamic loader's "failed
# to map segment", and EAGAIN from a thread whose stack could not be mapped.
_ALLOCATION_FAILED = re.compile(
    r"ErrorOutOf(Host|Device)Memory|bad_alloc|unable to allocate|out of memory"
    r"|Cannot allocate memory|failed to map segment|Resource temporarily unavailable",
    re.IGNORECASE,
)
# Other failures at the limit say nothing of memory: a SIGSEGV (a refused allocation used
# unchecked), lavapipe's ErrorInitializationFailed, or a render that hangs until --timeout (a
# worker thread that never started). They count when the runner's VmData, the number the limit
# bounds, was seen this close to it (the refused allocation is often a thread stack or smaller).
_NEAR_LIMIT = 32 * MIB
# How often VmData is read while the runner runs.
_DATA_SAMPLE_S = 0.05


def _limited(command: list[str], runner: Path, memory_limit: int) -> list[str]:
    """The command run under `prlimit --data=LIMIT`: prlimit sets the limit on itself and execs
    the runner (the same process, so a kill still reaches it). Setting it in the child through
    preexec_fn is unsafe in a process with threads, as the service is."""
    import resource  # POSIX only, as prlimit is

    if memory_limit <= 0:
        raise ValueError(f"a memory limit must be a positive number of bytes, not {memory_limit}")
    _, hard = resource.getrlimit(resource.RLIMIT_DATA)
    if hard != resource.RLIM_INFINITY and memory_limit > hard:
        raise ValueError(
            f"a memory limit of {memory_limit / MIB:g} MiB is above this process's own "
            f"(hard RLIMIT_DATA of {hard / MIB:g} MiB)"
        )
    prlimit = shutil.which("prlimit")
    if prlimit is None:
        raise RunnerError("a memory limit needs util-linux's prlimit, which is not on PATH", 1, "")
    # Checked here, as Popen would: with prlimit in front, a missing runner is prlimit's exit 127.
    if shutil.which(command[0]) is None:
        raise RunnerNotFoundError(f"cannot start the runner {runner}: no such executable file")
    return [prlimit, f"--data={memory_limit}", "--", *command]


class _DataWatch:
    """The largest VmData (bytes) of a running process, read from /proc/PID/status every
    `_DATA_SAMPLE_S`. Stop it before the process is reaped, so that a pid used again is never
    read."""

    def __init__(self, pid: int) -> None:
        self.peak = 0
        self._status = Path(f"/proc/{pid}/status")
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._watch, daemon=True)
        self._thread.start()

    def _watch(self) -> None:
        while True:
            try:
                for line in self._status.read_text(encoding="ascii").splitlines():
                    if line.startswith("VmData:"):  # "VmData:    214016 kB"
                        self.peak = max(self.peak, int(line.split()[1]) * 1024)
            except (OSError, ValueError, IndexError):
                pass  # not started yet, or gone (a zombie has no VmData line)
            if self._done.wait(_DATA_SAMPLE_S):
                return

    def stop(self) -> int:
        self._done.set()
        self._thread.join()
        return self.peak


# What the runner's crash handler writes (runner/src/crash_report.hpp): its VmData at the
# moment it crashed, which sampling from outside misses when the crash comes within a sample.
_CRASHED_WITH = re.compile(r"vkvol-runner: crashed by signal \d+ with VmData (\d+) kB")


def _over_memory_limit(stderr: str, data_peak: int, limit: int) -> bool:
    """Whether a failed run failed because of its memory limit: an allocation failure in its
    own words, or its VmData (seen while it ran, or told by its crash handler) within
    `_NEAR_LIMIT` of the limit."""
    for crashed in _CRASHED_WITH.finditer(stderr):
        data_peak = max(data_peak, int(crashed.group(1)) * 1024)
    return _ALLOCATION_FAILED.search(stderr) is not None or data_peak >= limit - _NEAR_LIMIT


def _start(
    command: list[str],
    runner: Path,
    env: dict[str, str] | None = None,
    memory_limit: int | None = None,
) -> subprocess.Popen[str]:
    if memory_limit is not None:
        command = _limited(command, runner, memory_limit)
    try:
        return subprocess.Popen(
            command,
            env=None if env is None else {**os.environ, **env},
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


def _event(text: str) -> Event | str:
    """A stdout line's event, or the line itself when it is not one."""
    try:
        return parse_event(json.loads(text))
    except (ValueError, ValidationError):
        return text


def run_render(
    job_path: Path,
    out_dir: Path,
    *,
    validation: bool = False,
    device: str | None = None,
    runner: Path | None = None,
    progress: bool = True,
    repeat: int = 1,
    warm_up: bool = False,
    on_event: Callable[[Event], None] | None = None,
    names: Callable[[str], str] | None = None,
    timeout: float | None = None,
    partial: bool = False,
    kill_after: float | None = None,
    env: dict[str, str] | None = None,
    stop: threading.Event | None = None,
    memory_limit: int | None = None,
) -> RenderResult:
    """Run `vkvol-runner render JOB --out DIR`, with a progress bar (and its ETA) on stderr
    unless `progress` is False.

    `repeat` and `warm_up` are the runner's `--repeat N` and `--warm-up`; `on_event` sees each
    event as it arrives (a sweep records each image as soon as it is written); `names` rewrites
    the runner's messages (staged files back to the user's); `timeout` is its --timeout (the
    seconds one render may take); with `partial`, a run in which some images failed alone (the
    runner's exit 5 after its manifest) returns, its manifest listing them in `failed`; past
    `kill_after` seconds of wall time the runner is killed (RunnerKilled), and as soon as `stop`
    is set (RunnerStopped); `env` adds to its environment; `memory_limit` caps its private
    writable memory (RLIMIT_DATA, bytes), and a run that failed, crashed or hung against it
    raises RunnerOutOfMemory. Raises RunnerError with the runner's stderr and exit code when
    it fails, or when its output breaks the protocol.
    """
    runner = find_runner() if runner is None else runner
    command = render_command(
        runner, job_path, out_dir, validation=validation, device=device, repeat=repeat,
        warm_up=warm_up, timeout=timeout,
    )  # fmt: skip
    events: list[Event] = []
    stray: list[str] = []
    stderr_lines: list[str] = []
    process = _start(command, runner, env, memory_limit)
    assert process.stdout is not None and process.stderr is not None
    data = _DataWatch(process.pid) if memory_limit is not None else None
    fired = threading.Event()

    def kill() -> None:
        fired.set()
        process.kill()

    watchdog = threading.Timer(kill_after, kill) if kill_after is not None else None
    if watchdog is not None:
        watchdog.start()
    stopped = threading.Event()
    done = threading.Event()

    def stop_when_asked() -> None:
        assert stop is not None
        while not done.is_set():
            if stop.wait(0.1):
                stopped.set()
                process.kill()
                return

    stopper = threading.Thread(target=stop_when_asked, daemon=True) if stop is not None else None
    if stopper is not None:
        stopper.start()
    # stderr is drained by a thread so that a chatty runner never blocks on a full pipe.
    drain = threading.Thread(target=_drain, args=(process.stderr, stderr_lines), daemon=True)
    drain.start()
    try:
        with _progress(progress) as bar:
            task = bar.add_task("compiling", total=None)
            for line in process.stdout:
                if not line.strip():
                    continue
                event = _event(line.strip())
                if isinstance(event, str):
                    stray.append(event)
                    continue
                events.append(event)
                _show(bar, task, event)
                if on_event is not None:
                    on_event(event)
        if data is not None:
            # Linux frees a process's memory before it closes its files: once stdout is closed
            # there is nothing left to read, and the pid is not reaped yet.
            data.stop()
        returncode = process.wait()
    finally:
        done.set()
        if watchdog is not None:
            watchdog.cancel()
        if data is not None:
            data.stop()
        if process.poll() is None:
            process.kill()
            process.wait()
        drain.join(timeout=5)
        process.stdout.close()
        process.stderr.close()
    stderr = "".join(stderr_lines)
    if names is not None:
        stderr = names(stderr)
    if stopped.is_set() and returncode == -signal.SIGKILL:
        raise RunnerStopped("vkvol-runner was stopped, as asked", exit_code(returncode), stderr)
    if (
        data is not None
        and memory_limit is not None
        and not _returns(exit_code(returncode), events, partial)
        and _over_memory_limit(stderr, data.peak, memory_limit)
    ):
        raise RunnerOutOfMemory(
            f"the runner went over its memory limit of {memory_limit / MIB:g} MiB "
            f"{where_it_stopped(events)}",
            exit_code(returncode),
            stderr,
            memory_limit,
        )
    if fired.is_set() and returncode == -signal.SIGKILL:
        raise RunnerKilled(
            f"vkvol-runner was killed after {kill_after:g} s of wall time "
            f"{where_it_stopped(events)}",
            exit_code(returncode),
            stderr,
        )
    return _result(out_dir, exit_code(returncode), events, stray, stderr, partial)


# What the runner's exit codes mean (runner/src/result.hpp, docs/job-format.md); a render past
# --timeout is the one callers tell apart.
EXIT_TIMEOUT = 6
RUNNER_EXIT_CODES = {
    1: "a bad command line",
    2: "bad input",
    3: "a Vulkan failure",
    4: "validation messages",
    5: "the driver cut the shader's loops short",
    6: "a render ran past --timeout",
}


_CRASHES = {signal.SIGSEGV, signal.SIGBUS, signal.SIGILL, signal.SIGFPE, signal.SIGABRT}


def where_it_stopped(events: Sequence[Event]) -> str:
    """What the runner was doing when it stopped, from its last event."""
    last = events[-1] if events else None
    if last is None:
        return "before it compiled anything"
    if isinstance(last, StartEvent):
        return f"while rendering the first of {last.images} image(s)"
    if isinstance(last, ImageEvent):
        if last.index + 1 < last.images:
            return (
                f"while rendering image {last.index + 2} of {last.images}, after {last.name} "
                "was written"
            )
        return f"after its last image ({last.name}) was written"
    if isinstance(last, DoneEvent):
        return "after it wrote its manifest"
    return f"after compiling {last.technique} shader {last.shader}, before rendering"


def failure_message(code: int, events: Sequence[Event]) -> str:
    """The one-line reason of a failed run: its exit code's meaning, or the signal that ended it
    (a crash, in the driver's compiler say) and what it was doing."""
    try:
        ended_by = signal.Signals(code - 128) if code > 128 else None
    except ValueError:
        ended_by = None
    if ended_by is not None:
        cause = (
            "it crashed (inside the driver, often its shader compiler, or in the runner)"
            if ended_by in _CRASHES
            else "it was stopped from outside (or, for SIGKILL, by the kernel for want of memory)"
        )
        return (
            f"vkvol-runner ended by {ended_by.name} (exit code {code}) "
            f"{where_it_stopped(events)}: {cause}"
        )
    meaning = RUNNER_EXIT_CODES.get(code, "an unknown failure")
    return f"vkvol-runner failed with exit code {code} ({meaning})"


# The runner's exit code when some images failed alone (their loops cut short) and the others
# were written, with a manifest that lists both.
EXIT_IMAGES_FAILED = 5


def _returns(code: int, events: Sequence[Event], partial: bool) -> bool:
    """Whether a run's exit code is one `run_render` returns from: 0, or with `partial` the exit
    code of some images failed after a manifest was written."""
    done = any(isinstance(event, DoneEvent) for event in events)
    return code == 0 or (partial and code == EXIT_IMAGES_FAILED and done)


def _result(
    out_dir: Path, code: int, events: list[Event], stray: list[str], stderr: str, partial: bool
) -> RenderResult:
    if not _returns(code, events, partial):
        raise RunnerError(failure_message(code, events), code, stderr)
    done = next((e for e in reversed(events) if isinstance(e, DoneEvent)), None)
    if done is None:
        detail = f"; its stdout had: {stray[-1]}" if stray else ""
        raise RunnerError(f"vkvol-runner exited 0 without a 'done' event{detail}", 1, stderr)
    path = Path(done.manifest)
    try:
        manifest = Manifest.model_validate_json(path.read_bytes())
    except OSError as error:
        raise RunnerError(f"cannot read the runner's manifest {path}: {error}", 1, stderr) from None
    except ValidationError as error:
        raise RunnerError(
            f"the runner's manifest {path} does not match docs/schema/manifest.schema.json: "
            f"{error}",
            1,
            stderr,
        ) from None
    return RenderResult(out_dir, path, manifest, events, stderr)


def _show(progress: Progress | _NoProgress, task: TaskID, event: Event) -> None:
    if isinstance(event, StartEvent):
        progress.update(task, description="rendering", total=event.images)
    elif isinstance(event, ImageEvent):
        progress.update(task, description=f"rendered {event.name}", advance=1)
    elif isinstance(event, FailedEvent):
        progress.update(task, description=f"failed {event.name}", advance=1)
    elif isinstance(event, DoneEvent):
        progress.update(task, description="done")
