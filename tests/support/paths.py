"""Where the checkout's files are, as the tests see them."""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
TESTS = REPO_ROOT / "tests"
SCENES = REPO_ROOT / "scenes"
SHADERS = REPO_ROOT / "shaders"
DATA = TESTS / "data"
TOOLS = TESTS / "tools"
# python3-openvdb imports under Debian's own Python only.
SYSTEM_PYTHON = "/usr/bin/python3"
