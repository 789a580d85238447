"""The sweep tool's benchmarks, each a ratio measured side by side in one run:

1. one sweep against one process per image: 64 fireball images at 256x256 and 32 steps (a
   sweep over `volume.time`), as one `vkvol-runner` process against 64 separate runs of the
   same points (each with the warm SPIR-V and pipeline caches, as a user's loop would have);
2. the Pareto gain of jitter, early exit, empty-space skipping, the octave limit and the light
   volume against plain uniform stepping (and shadow rays): the GPU time each needs to reach the
   same error, on the fireball, on a 3D texture scene and on that scene lit, from `vkvol sweep`
   over the step count, the variants interleaved point by point in one sweep (`--rounds N`:
   N such sweeps, each point its least time);
3. throughput: samples per second per technique.

    .venv/bin/python bench/sweeps.py [--out bench/out/sweeps] [--repeat 3] [--rounds 1]
        [--device SEL] [--only processes|gain|throughput] [--scenes fireball|smoke|lit]

Writes DIR/sweeps.md (copied into bench/RESULTS.md by hand) and the sweeps' own reports. Not a
test: only the ratios of one run mean much on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pipeline"))

import numpy as np  # noqa: E402
from vkvol.job.build import build_job, write_job  # noqa: E402
from vkvol.job.manifest import read_manifest  # noqa: E402
from vkvol.job.stage import Stager  # noqa: E402
from vkvol.runner import find_runner  # noqa: E402
from vkvol.scene import load_scene  # noqa: E402
from vkvol.sweep import config_from, expand, merge_jobs, parse_param, run_sweep  # noqa: E402
from vkvol.sweep.params import as_override  # noqa: E402

FIREBALL = ROOT / "scenes" / "fireball.toml"
SMOKE = ROOT / "bench" / "scenes" / "smoke-unlit.toml"
LIT_SMOKE = ROOT / "scenes" / "smoke-texture.toml"


def _runner(runner: Path, job: Path, out: Path, device: str | None) -> float:
    command = [str(runner), "render", str(job), "--out", str(out)]
    if device:
        command += ["--device", device]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"runner failed: {done.stderr}")
    return elapsed


def one_process_against_many(work: Path, device: str | None) -> dict[str, Any]:
    """64 images, one process against 64."""
    runner = find_runner()
    size = ["image.width=256", "image.height=256", "render.steps=32"]
    points = expand(FIREBALL, [parse_param("volume.time=0:6.3:64")], overrides=size)
    single = work / "single"
    stager = Stager(single)
    jobs = [
        build_job(point.scene, f"t{point.index:02d}", stager, origin=str(FIREBALL))
        for point in points
    ]
    write_job(merge_jobs(jobs), single)
    # Warm the caches (both ways use them) and the file system once.
    _runner(runner, single / "job.json", single / "warm", device)
    sweep_s = _runner(runner, single / "job.json", single / "out", device)
    manifest = read_manifest(single / "out")
    gpu_s = sum(image["gpu_ms"] for image in manifest["images"]) / 1e3
    separate_s = 0.0
    for index, point in enumerate(points):
        folder = work / f"separate-{index:02d}"
        job = build_job(point.scene, f"t{point.index:02d}", Stager(folder), origin=str(FIREBALL))
        write_job(job, folder)
        separate_s += _runner(runner, folder / "job.json", folder / "out", device)
    return {
        "images": len(jobs),
        "sweep_s": sweep_s,
        "separate_s": separate_s,
        "ratio": separate_s / sweep_s,
        "gpu_s": gpu_s,
        "pipelines": manifest["pipelines"],
        "device": manifest["device"]["name"],
    }


def _time_at(curve: list[tuple[float, float]], error: float) -> float | None:
    """GPU ms at which a curve of (ms, error), sorted by ms, first reaches `error`, interpolated
    log-log between the points on either side; None if it never does."""
    best = math.inf
    previous: tuple[float, float] | None = None
    for ms, err in sorted(curve):
        if err <= error:
            if previous is None or previous[1] <= error:
                return ms
            (m0, e0), (m1, e1) = previous, (ms, err)
            if e0 == e1 or e1 <= 0:
                return ms
            f = (math.log(error) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(m0) + f * (math.log(m1) - math.log(m0)))
        if err < best:
            best, previous = err, (ms, err)
    return None


def _scene_value(scene: Any, key: str) -> Any:
    """A dotted key's value in a loaded scene, as a sweep writes it (off is `false`)."""
    value = scene
    for part in key.split("."):
        value = getattr(value, part)
    return False if value is None else value


Variant = list[str] | Callable[[int], list[str]]


def pareto_gain(
    scene: Path, variants: dict[str, Variant], steps: str, base: list[str], work: Path,
    repeat: int, device: str | None, levels: list[float], rounds: int = 1,
) -> dict[str, Any]:  # fmt: skip
    """The time each variant takes to reach each error level against the plain variant's, from
    its renders over the step count. The variants are interleaved: a round is one sweep (one
    runner process) of every step count with every variant rendered one after the other at it,
    so that this machine's drift (its speed changes by up to 2x over minutes) moves every
    variant's curve alike instead of becoming the ratio of two sweeps made minutes apart. With
    several rounds each point keeps its least time."""
    counts = [int(count) for count in steps.split(",")]
    labels = list(variants)

    def sets_of(label: str, count: int) -> dict[str, str]:
        """A variant's overrides at a step count: a list, or a function of the count (a length
        step, say); `render.steps` is the count unless the variant sets it."""
        overrides = variants[label]
        listed = overrides(count) if callable(overrides) else overrides
        return {"render.steps": str(count), **dict(o.split("=", 1) for o in listed)}

    table = {(label, count): sets_of(label, count) for count in counts for label in labels}
    keys = sorted({key for sets in table.values() for key in sets} - {"render.steps"})
    loaded = load_scene(scene, base)
    off = {key: as_override(key, _scene_value(loaded, key)).split("=", 1)[1] for key in keys}
    columns: dict[str, list[str]] = {key: [] for key in ["render.steps", *keys]}
    for count in counts:
        for label in labels:
            point = {**off, **table[label, count]}
            for key, values in columns.items():
                values.append(point[key])
    params = [f"{key}={','.join(values)}" for key, values in columns.items()]
    points: dict[str, dict[int, dict[str, Any]]] = {label: {} for label in variants}
    reports: dict[str, dict[str, Any]] = {}
    for round_index in range(rounds):
        out = work / (scene.stem if rounds == 1 else f"{scene.stem}-round{round_index + 1}")
        config = config_from(
            scene, out, params=params, zip_values=True, repeat=repeat, overrides=base,
            device=device,
        )  # fmt: skip
        config.references_dir = work / f"{scene.stem}-references"  # one for all the rounds
        outcome = run_sweep(config, say=lambda line: print(f"  {line}", flush=True))
        assert outcome.summary is not None
        for p in outcome.summary.points:
            label = labels[p.index % len(labels)]
            count = counts[p.index // len(labels)]
            seen = points[label].get(count)
            if seen is None or p.gpu_ms < seen["gpu_ms"]:
                points[label][count] = {"steps": count, "gpu_ms": p.gpu_ms, "flip": p.flip}
        for label in labels:
            reports[label] = {
                "reference": outcome.summary.reference,
                "device": outcome.summary.device,
                "rounds": rounds,
                "interleaved": True,
            }
    curves: dict[str, list[tuple[float, float]]] = {}
    for label, by_steps in points.items():
        ordered = [by_steps[count] for count in sorted(by_steps)]
        reports[label]["points"] = ordered
        curves[label] = [(p["gpu_ms"], p["flip"]) for p in ordered]
    rows = []
    plain = curves["plain"]
    for level in levels:
        plain_ms = _time_at(plain, level)
        row: dict[str, Any] = {"flip": level, "plain": plain_ms}
        for label, curve in curves.items():
            if label == "plain":
                continue
            ms = _time_at(curve, level)
            row[label] = ms
            row[f"{label} gain"] = plain_ms / ms if plain_ms and ms else None
        rows.append(row)
    return {"rows": rows, "sweeps": reports}


def throughput(work: Path, repeat: int, device: str | None) -> dict[str, Any]:
    out = work / "throughput"
    config = config_from(
        FIREBALL, out, params=["render.technique=compute,fragment,slices"], repeat=repeat,
        overrides=["image.width=256", "image.height=256", "render.steps=128"], device=device,
    )  # fmt: skip
    # Only the times count here: a converged render at 256 and 512 steps as the reference takes
    # seconds, where the fp64 integration takes a minute of numpy.
    config.reference, config.reference_steps = "converged", 256
    outcome = run_sweep(config, say=lambda line: print(f"  {line}", flush=True))
    assert outcome.summary is not None
    return {
        p.technique: {"gpu_ms": p.gpu_ms, "samples": p.samples, "rate": p.samples_per_second}
        for p in outcome.summary.points
    } | {"device": outcome.summary.device}


def _majorant_steps(count: int) -> list[str]:
    """Steps sized by the max grid's majorant, `8 / count` of optical depth each at a cell's
    majorant (the smoke's densest cells, extinction 10, then take steps of 0.8 / count, finer
    than `count` equal steps over its box's side of 2); the cap well above any ray's need."""
    return ['render.step_mode="majorant"', f"render.optical_step={8.0 / count:.6g}",
            "render.steps=4096", "volume.empty_space_skipping=true"]  # fmt: skip


def _f32_smoke(out: Path) -> Path:
    """The smoke's voxels as f32: lavapipe filters u8 textures in 8-bit fixed point, which alone
    keeps the u8 smoke at mean FLIP 0.045 from the fp64 reference at any step count."""
    voxels = out / "smoke64-f32.raw"
    raw = np.fromfile(ROOT / "scenes" / "data" / "smoke64.raw", dtype=np.uint8)
    (raw.astype("<f4") / 255.0).tofile(voxels)
    return voxels


def _ms(value: float | None) -> str:
    return "not reached" if value is None else f"{value:.1f}"


def _gain(value: float | None) -> str:
    return "—" if value is None else f"{value:.2f}×"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "sweeps")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--device", help="the runner's --device")
    parser.add_argument(
        "--rounds", type=int, default=1,
        help="sweeps of every variant of a gain scene, each point at its least time",
    )  # fmt: skip
    parser.add_argument("--only", choices=("processes", "gain", "throughput"), action="append")
    parser.add_argument(
        "--scenes", choices=("fireball", "smoke", "lit"), action="append",
        help="the gain's scenes (default: all three)",
    )  # fmt: skip
    args = parser.parse_args()
    gain_scenes = set(args.scenes or ("fireball", "smoke", "lit"))
    only = set(args.only or ("processes", "gain", "throughput"))
    args.out.mkdir(parents=True, exist_ok=True)
    lines: list[str] = []
    results: dict[str, Any] = {}

    if "processes" in only:
        work = args.out / "processes"
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        r = one_process_against_many(work, args.device)
        results["processes"] = r
        lines += [
            f"### One sweep against one process per image ({r['device']})",
            "",
            f"{r['images']} fireball images at 256×256 and 32 steps (`volume.time` swept, one "
            f"pipeline: {len(r['pipelines'])} built), warm caches both ways:",
            "",
            "| | wall s | per image ms |",
            "| --- | ---: | ---: |",
            f"| one runner process | {r['sweep_s']:.2f} | {1e3 * r['sweep_s'] / r['images']:.1f} |",
            f"| {r['images']} runner processes | {r['separate_s']:.2f} | "
            f"{1e3 * r['separate_s'] / r['images']:.1f} |",
            f"| GPU time of the renders (in the one process) | {r['gpu_s']:.2f} | "
            f"{1e3 * r['gpu_s'] / r['images']:.1f} |",
            "",
            f"One process is **{r['ratio']:.1f}×** faster (target ≥ 10×).",
            "",
        ]
        print("\n".join(lines[-12:]), flush=True)

    if "gain" in only:
        levels = [0.04, 0.02, 0.01]
        size = ["image.width=256", "image.height=256"]
        results["gain"] = {}
        gains = []
        if "fireball" in gain_scenes:
            fireball = pareto_gain(
                FIREBALL,
                {
                    # Plain stops no transparent sample's turbulence early (the default does).
                    "plain": ["render.noise_early_out=false"],
                    "jitter": ["render.noise_early_out=false", "render.jitter=true"],
                    "early exit": ["render.noise_early_out=false", "render.early_exit=0.99"],
                    "noise early out": [],
                    "noise early out + jitter": ["render.jitter=true"],
                    "noise early out + jitter + octaves 1": [
                        "render.jitter=true", "render.octave_limit=1",
                    ],
                },
                "8,12,16,24,32,48,64,96,128,192,256", size, args.out / "gain", args.repeat,
                args.device, levels, args.rounds,
            )  # fmt: skip
            results["gain"]["fireball"] = fireball
            gains.append(("fireball", fireball))
        if "smoke" in gain_scenes:
            voxels = _f32_smoke(args.out)
            smoke_base = [*size, f'volume.file="{voxels.absolute()}"', 'volume.type="f32"']
            smoke = pareto_gain(
                SMOKE,
                {
                    "plain": [],
                    "jitter": ["render.jitter=true"],
                    "skipping": ["volume.empty_space_skipping=true"],
                    "all three": [
                        "render.jitter=true", "render.early_exit=0.99",
                        "volume.empty_space_skipping=true",
                    ],
                    "majorant": _majorant_steps,
                    "majorant + jitter": lambda count: [
                        *_majorant_steps(count), "render.jitter=true"
                    ],
                },
                "8,12,16,24,32,48,64,96,128,192,256", smoke_base, args.out / "gain", args.repeat,
                args.device, levels, args.rounds,
            )  # fmt: skip
            results["gain"]["smoke"] = smoke
            gains.append(("unlit smoke texture (f32 voxels)", smoke))
        if "lit" in gain_scenes:
            # The lit smoke with 32-step shadow rays from every sample (plain) against the light
            # volume instead, scored against the fp64 reference (its shadow rays refined with its
            # eye rays).
            voxels = _f32_smoke(args.out)
            lit_base = [
                *size, f'volume.file="{voxels.absolute()}"', 'volume.type="f32"',
                "lighting.shadow_steps=32",
            ]  # fmt: skip
            faster = ["render.jitter=true", "volume.empty_space_skipping=true"]
            grid = ["lighting.shadow_steps=0", "lighting.light_volume"]
            lit = pareto_gain(
                LIT_SMOKE,
                {
                    "plain": [],
                    "jitter + skipping": faster,
                    "light volume 64": [grid[0], f"{grid[1]}=64"],
                    "light volume 64 + jitter + skipping": [grid[0], f"{grid[1]}=64", *faster],
                    "light volume 96 + jitter + skipping": [grid[0], f"{grid[1]}=96", *faster],
                },
                "8,12,16,24,32,48,64,96,128,192,256", lit_base, args.out / "gain", args.repeat,
                args.device, levels, args.rounds,
            )  # fmt: skip
            results["gain"]["lit"] = lit
            gains.append(("lit smoke texture (f32 voxels, 32 shadow steps)", lit))
        for title, gain in gains:
            labels = [k for k in gain["rows"][0] if k not in ("flip", "plain") and "gain" not in k]
            device = next(iter(gain["sweeps"].values()))["device"]
            lines += [
                f"### Pareto gain on the {title} ({device})",
                "",
                f"GPU ms to reach a mean FLIP against the reference "
                f"({next(iter(gain['sweeps'].values()))['reference']}), interpolated log-log "
                "along each variant's sweep of the step count; gain = plain / variant "
                "(target ≥ 3×):",
                "",
                "| FLIP | plain ms | " + " | ".join(f"{k} ms | gain" for k in labels) + " |",
                "| ---: | ---: | " + " | ".join("---: | ---:" for _ in labels) + " |",
            ]
            for row in gain["rows"]:
                cells = [f"{row['flip']:g}", _ms(row["plain"])]
                for k in labels:
                    cells += [_ms(row[k]), _gain(row[f"{k} gain"])]
                lines.append("| " + " | ".join(cells) + " |")
            lines.append("")
        print("\n".join(lines), flush=True)

    if "throughput" in only:
        t = throughput(args.out, args.repeat, args.device)
        results["throughput"] = t
        lines += [
            f"### Throughput per technique ({t['device']})",
            "",
            "The fireball at 256×256 and 128 steps (slices: 128 slices), median of the repeats:",
            "",
            "| technique | GPU ms | samples | Msamples/s |",
            "| --- | ---: | ---: | ---: |",
        ]
        for technique in ("compute", "fragment", "slices"):
            row = t[technique]
            rate = row["rate"] / 1e6
            lines.append(f"| {technique} | {row['gpu_ms']:.1f} | {row['samples']} | {rate:.1f} |")
        lines.append("")

    (args.out / "sweeps.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (args.out / "sweeps.json").write_text(json.dumps(results, indent=2, default=str) + "\n")
    print(f"\nwritten {args.out / 'sweeps.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
