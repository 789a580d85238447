"""The fp64 reference's speed, measured side by side in one run: the whole-image step doubling
(`integrator.converge`, one process, every ray marched again at every doubling) against the
per-ray doubling on every core (`converge.converge_rays`), on the README's fireball at
SIZE x SIZE and tolerance 1e-3, with the largest difference between the two images (each is
within about the tolerance of the limit, so they may differ by about that much). That an
interrupted reference resumes at its last doubling is tested (tests/unit/cpu/test_converge.py).

    .venv/bin/python bench/references.py [--size 256] [--out bench/out/references]

Writes DIR/references.md (copied into bench/RESULTS.md by hand). Not a test: only the ratios of
one run mean much on a shared machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pipeline"))

import numpy as np  # noqa: E402
from vkvol.cpu.assets import volume_assets  # noqa: E402
from vkvol.cpu.converge import converge_rays, worker_count  # noqa: E402
from vkvol.cpu.integrator import converge  # noqa: E402
from vkvol.cpu.reference import march_scene, scene_view  # noqa: E402
from vkvol.cpu.volumes import volume_samples  # noqa: E402
from vkvol.scene import load_scene  # noqa: E402

FIREBALL = ROOT / "scenes" / "fireball.toml"
TOLERANCE = 1e-3


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "references")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    size = [f"image.width={args.size}", f"image.height={args.size}"]
    scene = load_scene(FIREBALL, size)
    assets = volume_assets(scene, args.out / "assets", None)

    started = time.perf_counter()
    old = converge(lambda steps: march_scene(scene, steps, assets), TOLERANCE)
    old_s = time.perf_counter() - started

    view = scene_view(scene, assets)

    def volume(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return volume_samples(scene.volume, p, assets)

    started = time.perf_counter()
    new = converge_rays(view, volume, TOLERANCE)
    new_s = time.perf_counter() - started

    difference = float(np.max(np.abs(new.image - old.image)))
    lines = [
        f"## The fp64 reference (fireball {args.size}x{args.size}, tolerance {TOLERANCE:g}, "
        f"lavapipe machine, {worker_count()} cores)",
        "",
        "| method | seconds | steps | last change |",
        "| --- | ---: | ---: | ---: |",
        f"| whole image doubled, 1 process | {old_s:.1f} | {old.steps} | {old.change:.2e} |",
        f"| per ray, {worker_count()} processes | {new_s:.1f} | {new.steps} | {new.change:.2e} |",
        "",
        f"Speed-up {old_s / new_s:.1f}x; the two images differ by at most {difference:.2e} "
        f"(the tolerance is {TOLERANCE:g}).",
    ]
    (args.out / "references.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
