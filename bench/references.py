"""The fp64 reference's speed, measured side by side in one run, on the README's scenes at
tolerance 1e-3:

- the per-ray step doubling on every core (`converge.converge_rays`) with the pipeline of
  this checkout, against the same code at an earlier commit (`--baseline REV`, exported with
  `git archive` and run in its own process, so that nothing of this checkout's code is in it),
  and the largest difference between their images;
- the whole-image step doubling of `integrator.converge` (one process, every ray marched again
  at every doubling), as the first reference was made.

    .venv/bin/python bench/references.py [--size 96] [--baseline dbdd4e4] [--out DIR]

Writes DIR/references.md (copied into bench/RESULTS.md by hand). Not a test: only the ratios of
one run mean much on a shared machine. That an interrupted reference resumes at its last
doubling is tested (tests/unit/cpu/test_converge.py).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

# The numpy noise, before it was compiled with Numba.
DEFAULT_BASELINE = "dbdd4e4"
TOLERANCE = 1e-3
SCENES = {
    "fireball": ("scenes/fireball.toml", []),
    "explosion": ("scenes/explosion.toml", ["volume.time=0.6"]),
}


def _per_ray(scene_name: str, size: int, out: Path) -> dict[str, object]:
    """In this process (whichever pipeline is on the path): one per-ray reference, timed."""
    import vkvol
    from vkvol.cpu.assets import volume_assets
    from vkvol.cpu.converge import converge_rays
    from vkvol.cpu.reference import scene_view
    from vkvol.cpu.volumes import volume_samples
    from vkvol.scene import load_scene

    path, extra = SCENES[scene_name]
    scene = load_scene(ROOT / path, [f"image.width={size}", f"image.height={size}", *extra])
    assets = volume_assets(scene, out / "assets", None)
    started = time.perf_counter()
    converged = converge_rays(
        scene_view(scene, assets), lambda p: volume_samples(scene.volume, p, assets), TOLERANCE
    )
    seconds = time.perf_counter() - started
    np.save(out / "image.npy", converged.image)
    package = str(Path(vkvol.__file__).parent)
    return {"seconds": seconds, "steps": converged.steps, "change": converged.change,
            "package": package}  # fmt: skip


def _run_in(pipeline: Path, scene_name: str, size: int, out: Path) -> dict[str, Any]:
    """_per_ray in a fresh process with `pipeline` as the vkvol package."""
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(pipeline), VKVOL_ROOT=str(pipeline.parent))
    code = (
        "import json, sys; from pathlib import Path; sys.path.insert(0, sys.argv[1]);"
        "import references as r;"
        "print(json.dumps(r._per_ray(sys.argv[2], int(sys.argv[3]), Path(sys.argv[4]))))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(ROOT / "bench"), scene_name, str(size), str(out)],
        env=env, capture_output=True, text=True, check=False,
    )  # fmt: skip
    if done.returncode != 0:
        raise SystemExit(f"the reference in {pipeline} failed:\n{done.stderr}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    if Path(result["package"]) != pipeline / "vkvol":
        raise SystemExit(f"the reference ran {result['package']}, not {pipeline / 'vkvol'}")
    return result


def _export(revision: str, into: Path) -> Path:
    """The checkout at `revision` (git archive), unpacked into `into`; its pipeline folder."""
    archive = into / "baseline.tar"
    subprocess.run(
        ["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(archive), revision],
        check=True,
    )
    with tarfile.open(archive) as tar:
        tar.extractall(into / "tree", filter="data")
    return into / "tree" / "pipeline"


def _whole_image(scene_name: str, size: int, out: Path) -> tuple[float, int]:
    from vkvol.cpu.assets import volume_assets
    from vkvol.cpu.integrator import converge
    from vkvol.cpu.reference import march_scene
    from vkvol.scene import load_scene

    path, extra = SCENES[scene_name]
    scene = load_scene(ROOT / path, [f"image.width={size}", f"image.height={size}", *extra])
    assets = volume_assets(scene, out / "assets", None)
    started = time.perf_counter()
    result = converge(lambda steps: march_scene(scene, steps, assets), TOLERANCE)
    return time.perf_counter() - started, result.steps


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--size", type=int, default=96)
    parser.add_argument("--baseline", default=DEFAULT_BASELINE, metavar="REV")
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "references")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    from vkvol.cpu.converge import worker_count

    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        baseline = _export(args.baseline, Path(scratch))
        for name in SCENES:
            before = _run_in(baseline, name, args.size, args.out / name / "before")
            after = _run_in(ROOT / "pipeline", name, args.size, args.out / name / "after")
            whole_s, whole_steps = _whole_image(name, args.size, args.out / name)
            difference = float(
                np.max(
                    np.abs(
                        np.load(args.out / name / "before" / "image.npy")
                        - np.load(args.out / name / "after" / "image.npy")
                    )
                )
            )
            rows.append((name, before, after, whole_s, whole_steps, difference))
    lines = [
        f"## The fp64 reference ({args.size}x{args.size}, tolerance {TOLERANCE:g}, "
        f"{worker_count()} cores, lavapipe machine)",
        "",
        f"| scene | per ray at {args.baseline} s | per ray now s | speed-up | most steps "
        "| images differ by | whole image, 1 process, now s |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for name, before, after, whole_s, whole_steps, difference in rows:
        lines.append(
            f"| {name} | {before['seconds']:.1f} | {after['seconds']:.1f} "
            f"| {before['seconds'] / after['seconds']:.1f}x | {after['steps']:.0f} "
            f"| {difference:.1e} | {whole_s:.1f} ({whole_steps} steps) |"
        )
    (args.out / "references.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "pipeline"))
    sys.exit(main())
