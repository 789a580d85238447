"""GPU time per technique for every example scene, and what each marcher feature costs.

    .venv/bin/python bench/techniques.py [--size 512] [--repeat 3] [--out bench/out/techniques]

Each variant is one image of one runner process per scene, repeated; the table reports the
median of the GPU timestamps (`gpu_ms` in the manifest) and the samples per second. These are
measurements on whatever device the runner picks (lavapipe by default); the device is printed.
Not a test: times on shared machines are noisy, so only ratios measured in one run mean much.
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pipeline"))

from vkvol.job.build import build_job, job_json  # noqa: E402
from vkvol.job.manifest import read_manifest  # noqa: E402
from vkvol.job.stage import Stager  # noqa: E402
from vkvol.runner import find_runner  # noqa: E402
from vkvol.scene import load_scene, parse_scene  # noqa: E402


def without_slice_conflicts(raw: dict[str, Any]) -> dict[str, Any]:
    """The features the slices technique cannot do, switched off, so that all three techniques
    render the same thing (as tests/test_technique_agreement.py does)."""
    render = raw.setdefault("render", {})
    for key in ("early_exit", "jitter", "compositing", "step_mode", "fp16", "opacity_correction"):
        render.pop(key, None)
    raw.get("geometry", {}).pop("background_image", None)
    return raw


FEATURES = {
    "fireball": [
        ("baseline (128 steps)", []),
        ("+ jitter", ["render.jitter=true"]),
        ("+ early exit 0.99", ["render.early_exit=0.99"]),
        ("+ lighting", ["lighting.direction=[0.3, 1.0, 0.4]"]),
        (
            "+ lighting and 16-step shadows",
            ["lighting.direction=[0.3, 1.0, 0.4]", "lighting.shadow_steps=16"],
        ),
        ("classic loop", ['render.compositing="classic"']),
        ("classic loop, fp16", ['render.compositing="classic"', "render.fp16=true"]),
        ("step length 0.01 (cap 512)", ['render.step_mode="length"', "render.steps=512"]),
    ],
}


def run_job(runner: Path, job: dict[str, Any], work: Path) -> dict[str, Any]:
    (work / "job.json").write_text(json.dumps(job))
    done = subprocess.run(
        [str(runner), "render", str(work / "job.json"), "--out", str(work / "out")],
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(f"runner failed: {done.stderr}")
    return read_manifest(work / "out")


def measure(
    runner: Path,
    scene_path: Path,
    variants: list[tuple[str, list[str]]],
    repeat: int,
    work: Path,
    for_all_techniques: bool = False,
) -> tuple[dict[str, Any], dict[str, tuple[float, float]]]:
    """One job with every variant repeated; returns the manifest and (median ms, samples/s)."""
    merged: dict[str, Any] | None = None
    for index, (_, overrides) in enumerate(variants):
        if for_all_techniques:
            raw = without_slice_conflicts(tomllib.loads(scene_path.read_text()))
            scene = parse_scene(raw, str(scene_path), overrides, base_dir=scene_path.parent)
        else:
            scene = load_scene(scene_path, overrides)
        job = job_json(
            build_job(
                scene, f"v{index}", Stager(work), origin=str(scene_path), assets_dir=work / "assets"
            )
        )
        if merged is None:
            merged = copy.deepcopy(job)
            merged["images"] = []
        for r in range(repeat):
            image = copy.deepcopy(job["images"][0])
            image["name"] = f"v{index}-r{r}"
            merged["images"].append(image)
    assert merged is not None
    manifest = run_job(runner, merged, work)
    results = {}
    for index, (label, _) in enumerate(variants):
        entries = [e for e in manifest["images"] if e["name"].startswith(f"v{index}-")]
        ms = statistics.median(e["gpu_ms"] for e in entries)
        rate = statistics.median(e["samples_per_second"] for e in entries)
        results[label] = (ms, rate)
    return manifest, results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "techniques")
    args = parser.parse_args()
    runner = find_runner()
    size = [f"image.width={args.size}", f"image.height={args.size}"]
    lines = []
    device = ""
    with tempfile.TemporaryDirectory() as temporary:
        work = Path(temporary)
        lines += [
            "| scene | compute ms | fragment ms | slices ms | compute Msamples/s |",
            "| --- | ---: | ---: | ---: | ---: |",
        ]
        for scene_path in sorted((ROOT / "scenes").glob("*.toml")):
            variants = [
                (technique, [*size, f'render.technique="{technique}"'])
                for technique in ("compute", "fragment", "slices")
            ]
            manifest, results = measure(runner, scene_path, variants, args.repeat, work, True)
            device = f"{manifest['device']['name']} ({manifest['device']['driver_info']})"
            ms = [f"{results[t][0]:.1f}" for t in ("compute", "fragment", "slices")]
            rate = results["compute"][1] / 1e6
            lines.append(f"| `{scene_path.stem}` | {' | '.join(ms)} | {rate:.1f} |")
            print(lines[-1], flush=True)
        lines += [
            "",
            "| fireball feature | ms | × baseline | Msamples/s |",
            "| --- | ---: | ---: | ---: |",
        ]
        variants = [(label, [*size, *o]) for label, o in FEATURES["fireball"]]
        _, results = measure(runner, ROOT / "scenes" / "fireball.toml", variants, args.repeat, work)
        base = results[variants[0][0]][0]
        for label, _ in variants:
            ms, rate = results[label]
            lines.append(f"| {label} | {ms:.1f} | {ms / base:.2f} | {rate / 1e6:.1f} |")
            print(lines[-1], flush=True)
    header = [
        f"Measured by `bench/techniques.py --size {args.size} --repeat {args.repeat}` on {device}: "
        "median GPU ms of the repeats in one runner process per scene.",
        "",
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "techniques.md").write_text("\n".join(header + lines) + "\n")
    print(f"\nwritten {args.out / 'techniques.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
