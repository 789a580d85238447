"""Compares two folders of example renders (scripts/render_examples.sh): the PNG previews byte
for byte, the EXRs' pixels bit for bit, and lists the EXR header attributes that differ.
Exits 1 when any preview or pixel differs."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import OpenEXR


def _exr(path: Path) -> tuple[np.ndarray, dict[str, str]]:
    with OpenEXR.File(str(path)) as exr:
        pixels = np.asarray(exr.channels()["RGBA"].pixels)
        return pixels.view(np.uint32), {k: str(v) for k, v in exr.header().items()}


def _names(keys: set[str]) -> str:
    """Attribute names, those sharing a `prefix:` with more than two others as `prefix:* (N)`."""
    groups: dict[str, list[str]] = {}
    for key in sorted(keys):
        groups.setdefault(key.rsplit(":", 1)[0] if key.count(":") > 1 else key, []).append(key)
    return ", ".join(
        f"{prefix}:* ({len(members)})" if len(members) > 3 else ", ".join(members)
        for prefix, members in groups.items()
    )


def _header_changes(a: dict[str, str], b: dict[str, str]) -> str:
    parts = []
    for label, keys in (
        ("removed", a.keys() - b.keys()),
        ("added", b.keys() - a.keys()),
        ("changed", {k for k in a.keys() & b.keys() if a[k] != b[k]}),
    ):
        if keys:
            parts.append(f"{label} {_names(set(keys))}")
    return "; header: " + "; ".join(parts) if parts else ""


def main(before: Path, after: Path) -> int:
    different = 0
    for old in sorted(before.glob("*/*.png")) + sorted(before.glob("*/*.exr")):
        new = after / old.relative_to(before)
        name = old.relative_to(before)
        if not new.is_file():
            print(f"missing: {name}")
            different += 1
        elif old.suffix == ".png":
            same = old.read_bytes() == new.read_bytes()
            print(f"{'identical' if same else 'DIFFERENT'}: {name}")
            different += not same
        else:
            (a, head_a), (b, head_b) = _exr(old), _exr(new)
            same = a.shape == b.shape and np.array_equal(a, b)
            shown = _header_changes(head_a, head_b)
            print(f"{'identical pixels' if same else 'DIFFERENT pixels'}: {name}{shown}")
            different += not same
    print(f"{different} file(s) differ")
    return 1 if different else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2])))
