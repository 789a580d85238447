"""The gallery's index rows, as `vkvol gallery` writes them and the README shows them."""

from __future__ import annotations

import re

from .paths import REPO_ROOT

GALLERY = REPO_ROOT / "docs" / "images" / "gallery"
ROW = re.compile(
    r"^\| `(?P<name>[^`]+)` \| !\[(?P=name)\]\((?P<png>[^)]+)\) \| (?P<technique>\w+) \| "
    r"(?P<width>\d+)x(?P<height>\d+) \| (?P<gpu_ms>[\d.]+) \|$"
)


def rows(text: str) -> list[re.Match[str]]:
    return [m for line in text.splitlines() if (m := ROW.match(line))]
