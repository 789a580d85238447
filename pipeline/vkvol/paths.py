"""Where the vkvol checkout is (shaders, the runner's build folder)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["default_cache_dir", "repo_root"]


def repo_root() -> Path:
    """The vkvol checkout (shaders, build): `$VKVOL_ROOT`, else the folder above `pipeline/`."""
    override = os.environ.get("VKVOL_ROOT")
    if override:
        return Path(override).resolve()
    return Path(__file__).resolve().parents[2]


def default_cache_dir() -> Path | None:
    """The cache folder, by the runner's rule (runner/src/cli_render.cpp, default_cache_dir):
    `$VKVOL_CACHE_DIR`, else `$XDG_CACHE_HOME/vkvol`, else `~/.cache/vkvol` (None without
    a home)."""
    if os.environ.get("VKVOL_CACHE_DIR"):
        return Path(os.environ["VKVOL_CACHE_DIR"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "vkvol"
    if os.environ.get("HOME"):
        return Path(os.environ["HOME"]) / ".cache" / "vkvol"
    return None
