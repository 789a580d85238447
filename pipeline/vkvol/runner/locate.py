"""Where the `vkvol-runner` binary is: `$VKVOL_RUNNER`, else the one `make` builds."""

from __future__ import annotations

import os
from pathlib import Path

from ..paths import repo_root

__all__ = ["RunnerNotFoundError", "find_runner"]


class RunnerNotFoundError(Exception):
    """No runner binary where it should be."""


def find_runner(root: Path | None = None) -> Path:
    """`$VKVOL_RUNNER`, else `<repo>/build/runner/vkvol-runner`."""
    override = os.environ.get("VKVOL_RUNNER")
    if override:
        path = Path(override)
        hint = "unset VKVOL_RUNNER to use the one `make` builds"
    else:
        path = (repo_root() if root is None else root) / "build" / "runner" / "vkvol-runner"
        hint = "run `make` in the vkvol checkout to build it"
    if not path.is_file():
        raise RunnerNotFoundError(f"the runner {path} does not exist; {hint}")
    if not os.access(path, os.X_OK):
        raise RunnerNotFoundError(f"the runner {path} is not executable; {hint}")
    return path
