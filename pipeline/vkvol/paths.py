"""Where the vkvol checkout is (shaders, the runner's build folder)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["repo_root"]


def repo_root() -> Path:
    """The vkvol checkout (shaders, build): `$VKVOL_ROOT`, else the folder above `pipeline/`."""
    override = os.environ.get("VKVOL_ROOT")
    if override:
        return Path(override).resolve()
    return Path(__file__).resolve().parents[2]
