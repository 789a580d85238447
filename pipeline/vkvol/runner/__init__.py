"""Driving `vkvol-runner`: finding it, rendering a job, choosing a device, reading volume files."""

from .devices import chosen_device
from .locate import RunnerNotFoundError, find_runner
from .process import (
    DEFAULT_TIMEOUT_S,
    MAX_TIMEOUT_S,
    RenderResult,
    RunnerError,
    RunnerKilled,
    RunnerOutOfMemory,
    RunnerStopped,
    render_command,
    run_render,
)

__all__ = [
    "DEFAULT_TIMEOUT_S",
    "MAX_TIMEOUT_S",
    "RenderResult",
    "RunnerError",
    "RunnerKilled",
    "RunnerNotFoundError",
    "RunnerOutOfMemory",
    "RunnerStopped",
    "chosen_device",
    "find_runner",
    "render_command",
    "run_render",
]
