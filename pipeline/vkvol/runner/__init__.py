"""Driving `vkvol-runner`: finding it, rendering a job, choosing a device, reading volume files."""

from .devices import chosen_device
from .locate import RunnerNotFoundError, find_runner
from .process import RenderResult, RunnerError, render_command, run_render

__all__ = [
    "RenderResult",
    "RunnerError",
    "RunnerNotFoundError",
    "chosen_device",
    "find_runner",
    "render_command",
    "run_render",
]
