"""What every `vkvol` command shares: its options, its error lines and exit codes, and SIGTERM
turned into a clean exit."""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from types import FrameType
from typing import TextIO

from ..bake import BakeError
from ..job.manifest import Manifest
from ..runner import DEFAULT_TIMEOUT_S, MAX_TIMEOUT_S, RunnerError, RunnerNotFoundError
from ..scene import SceneError

__all__ = [
    "EXIT_ENVIRONMENT",
    "EXIT_INTERRUPTED",
    "EXIT_NOT_FINITE",
    "EXIT_SCENE",
    "PIPELINE_ERRORS",
    "Interrupted",
    "add_device_options",
    "add_out",
    "add_overrides",
    "bounded_int",
    "error",
    "exit_on_sigterm",
    "failure",
    "not_finite_problems",
    "report_not_finite",
    "report_problems",
    "timeout_seconds",
    "unwritable_folder",
]

EXIT_SCENE = 2  # the scene (or a --set) is invalid
EXIT_ENVIRONMENT = 1  # no runner, cannot write the output folder
# The runner's own failures pass through with its exit codes (docs/job-format.md): 3 Vulkan,
# 4 validation messages, 5 loops cut by the driver, 6 timeout; a crash is 128 + its signal.
EXIT_NOT_FINITE = 7  # --strict: an image has NaN or infinite pixels or refused samples
EXIT_INTERRUPTED = 130  # Ctrl-C, as shells report SIGINT: 128 + 2


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, with what it stopped (the message `vkvol` prints)."""


PIPELINE_ERRORS = (SceneError, BakeError, RunnerNotFoundError, RunnerError)


def add_out(command: argparse.ArgumentParser) -> None:
    command.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")


def add_overrides(command: argparse.ArgumentParser, of: str = "") -> None:
    command.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"override a scene value{of}, e.g. --set render.steps=64 (VALUE is TOML; repeatable)",
    )


def add_device_options(command: argparse.ArgumentParser) -> None:
    command.add_argument(
        "--validation", action="store_true", help="enable the Vulkan validation layers"
    )
    command.add_argument("--device", metavar="SEL", help="which Vulkan device the runner uses")
    command.add_argument(
        "--timeout",
        type=timeout_seconds,
        metavar="S",
        help=f"seconds one render may take before the runner stops with exit code 6 (default "
        f"{DEFAULT_TIMEOUT_S:g}, at most {MAX_TIMEOUT_S:g})",
    )
    command.add_argument(
        "--strict",
        action="store_true",
        help=f"fail (exit code {EXIT_NOT_FINITE}) when an image has NaN or infinite pixels or "
        "samples with NaN, infinite or negative extinction, instead of warning",
    )


def timeout_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not 0.001 <= value <= MAX_TIMEOUT_S:  # also refuses NaN
        raise argparse.ArgumentTypeError(f"{text}: must be 0.001 to {MAX_TIMEOUT_S:g} seconds")
    return value


def bounded_int(
    low: int, high: int | None = None, bound: str = "", what: str = "a whole number"
) -> Callable[[str], int]:
    """An argparse type: a whole number from `low` to `high` (written plainly or as 1e6), its
    bound named by `bound` (a constant's name) in the error."""
    named = f" ({bound})" if bound else ""
    limits = f"{low} to {high}{named}" if high is not None else f">= {low}{named}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            try:
                number = float(text)
            except ValueError:
                number = math.nan
            if not number.is_integer():  # also NaN and infinities
                raise argparse.ArgumentTypeError(f"{text!r} is not {what}; give {limits}") from None
            value = int(number)
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{text}: must be {limits}")
        return value

    return parse


def unwritable_folder(out: Path) -> str | None:
    """Whether `out` can be written, proved before any work whose result would be lost: a file
    is made and removed in `out`, or in the nearest folder above it that exists (where `out`
    would be made), so nothing is left behind. None, else the one-line reason."""
    existing = next(p for p in (out.absolute(), *out.absolute().parents) if p.exists())
    if not existing.is_dir():
        return f"cannot write into {out}: {existing} is a file, not a folder"
    try:
        with tempfile.TemporaryFile(dir=existing):
            return None
    except OSError as problem:
        return f"cannot write into {out}: {problem.strerror or problem}"


def not_finite_problems(manifest: Manifest) -> list[str]:
    """One line per image whose pixels are not all finite or whose samples were refused."""
    return [f"{i.name}: {i.not_finite()}" for i in manifest.images if i.not_finite()]


def report_not_finite(manifest: Manifest, strict: bool) -> int:
    """Warn about (or with `strict`, fail on) images that are not all finite; the exit status."""
    return report_problems(not_finite_problems(manifest), strict)


def report_problems(problems: list[str], strict: bool) -> int:
    """Each line as a warning, or with `strict` as an error; EXIT_NOT_FINITE when strict."""
    for line in problems:
        if strict:
            error(line)
        else:
            print(f"vkvol: warning: {line}", file=sys.stderr)
    return EXIT_NOT_FINITE if problems and strict else 0


def error(message: str, stream: TextIO | None = None) -> None:
    """`vkvol: error: ...`, one line per line of the message, on stderr."""
    for line in message.splitlines() or [""]:
        print(f"vkvol: error: {line}", file=sys.stderr if stream is None else stream)


def failure(problem: Exception, scene: Path, after: str = "") -> int:
    """Report one of PIPELINE_ERRORS as every command does; return its exit status. `after`
    is added to a runner failure's message."""
    if isinstance(problem, SceneError):
        error(str(problem))
        return EXIT_SCENE
    if isinstance(problem, BakeError):
        error(f"{scene}: {problem}")
        return EXIT_SCENE
    if isinstance(problem, RunnerError):
        if problem.stderr:
            sys.stderr.write(
                problem.stderr if problem.stderr.endswith("\n") else problem.stderr + "\n"
            )
        error(f"{problem}{after}")
        return problem.exit_code
    error(str(problem))  # RunnerNotFoundError
    return EXIT_ENVIRONMENT


@contextlib.contextmanager
def exit_on_sigterm() -> Iterator[None]:
    """Turn SIGTERM into SystemExit, so that `finally` blocks stop the runner we started."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(signum: int, frame: FrameType | None) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
