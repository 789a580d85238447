"""Which Vulkan device a `--device` selector names, as the runner itself chooses it."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

from .locate import find_runner
from .process import RunnerError

__all__ = ["chosen_device"]


def chosen_device(selector: str | None, runner: Path | None = None) -> dict[str, Any]:
    """The device `vkvol-runner render --device SELECTOR` renders on (None: the default), as
    `vkvol-runner devices --json --select` describes it: so that selectors naming one device
    ("lavapipe", "llvmpipe", "0", none) are known to be one. Raises RunnerError when the
    selector names no device."""
    command = [str(runner or find_runner()), "devices", "--json", "--select", selector or ""]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        message = done.stderr.strip() or f"{command[0]} devices exited {done.returncode}"
        # The message is the whole report: no stderr to print beside it.
        raise RunnerError(message.removeprefix("vkvol-runner: error: "), done.returncode, "")
    try:
        (device,) = json.loads(done.stdout)
    except ValueError as error:
        message = f"{command[0]} devices: unreadable output ({error})"
        raise RunnerError(message, 1, done.stderr) from error
    if not isinstance(device, dict):
        raise RunnerError(f"{command[0]} devices: unreadable output", 1, done.stderr)
    return device
