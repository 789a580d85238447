"""What every `vkvol` command shares: its options, its error lines and exit codes, and SIGTERM
turned into a clean exit."""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import TextIO

from ..bake import BakeError
from ..runner import RunnerError, RunnerNotFoundError
from ..scene import SceneError

__all__ = [
    "EXIT_ENVIRONMENT",
    "EXIT_SCENE",
    "PIPELINE_ERRORS",
    "add_device_options",
    "add_out",
    "add_overrides",
    "error",
    "exit_on_sigterm",
    "failure",
]

EXIT_SCENE = 2  # the scene (or a --set) is invalid
EXIT_ENVIRONMENT = 1  # no runner, cannot write the output folder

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
