"""vkvol against Blender's Cycles on the same scene, side by side in one run: a 96^3 OpenVDB smoke
(bench/startup.py's) at 256x256, pure absorption, each renderer at the setting that reaches
mean FLIP <= 0.01 against the scene's fp64 reference, timed warm (a render in a process that
has rendered already) and as a whole fresh process.

    .venv/bin/python bench/blender_compare.py [--bpy-python PATH] [--runs 5] [--out DIR]

Cycles runs in its two volume modes: the default (unbiased null scattering), at the first of
16, 64, 256 and 1024 samples that reaches the budget (its fresh process is timed once: it takes
minutes), and ray marching (`volume_biased`) at 1
sample and the first step rate of 1, 0.5 and 0.25 that does. vkvol renders the scene as it is
(the compute marcher, 24 steps). Both run on this machine's 2 cores (Cycles with 2 threads,
lavapipe with its own). Blender's units and camera are checked first on a homogeneous box of
the same kind of file: its image against the box's reference.

Blender comes from PyPI (bpy 5.0.1, a 374 MB wheel for CPython 3.11); without --bpy-python it
is installed once into DIR/bpy-venv. bench/blender_render.py is the Blender side. Writes
DIR/blender.md (copied into bench/RESULTS.md by hand). Not a test: the ratios of one run are
what it measures.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pipeline"))
sys.path.insert(0, str(ROOT / "bench"))

import numpy as np  # noqa: E402
from startup import SMOKE_SCENE, smoke_scenes  # noqa: E402
from vkvol.files import read_rgba  # noqa: E402
from vkvol.metrics import compare  # noqa: E402
from vkvol.scene import load_scene  # noqa: E402

BPY = "bpy==5.0.1"
BUDGET = 0.01  # mean FLIP against the fp64 reference
THREADS = 2
DEFAULT_SAMPLES = (16, 64, 256, 1024)
STEP_RATES = (1.0, 0.5, 0.25)
BOX_DENSITY = 1.5
VKVOL = [str(ROOT / ".venv" / "bin" / "vkvol")]


def bpy_python(out: Path, given: Path | None) -> Path:
    if given is not None:
        return given
    venv = out / "bpy-venv"
    python = venv / "bin" / "python"
    if not python.is_file():
        base = Path(sys.base_prefix) / "bin" / "python3.11"
        subprocess.run([str(base), "-m", "venv", str(venv)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "-q", BPY], check=True)
    return python


def box_scene(work: Path) -> Path:
    """A homogeneous cube [-1, 1]^3 of density BOX_DENSITY: a 32^3 block of ones in an OpenVDB
    grid, at index 4..35 so that both renderers see zeros around it (vkvol's window is the block
    rounded out to whole leaf nodes, 0..39) and interpolate the same ramp across its faces."""
    work.mkdir(parents=True, exist_ok=True)
    n, margin = 32, 4
    np.save(work / "box.npy", np.ones((n, n, n), np.float32))
    voxel = 2.0 / n
    corner = -1 + voxel / 2 - margin * voxel  # the world centre of voxel 0
    spec = {
        "index_origin": [margin, margin, margin],
        "index_to_world": [
            [voxel, 0, 0, 0], [0, voxel, 0, 0], [0, 0, voxel, 0], [corner, corner, corner, 1],
        ],
    }  # fmt: skip
    (work / "box.json").write_text(json.dumps(spec), encoding="utf-8")
    subprocess.run(
        ["/usr/bin/python3", str(ROOT / "tests" / "tools" / "write_vdb_grid.py"),
         str(work / "box.vdb"), str(work / "box.npy"), str(work / "box.json")],
        check=True,
    )  # fmt: skip
    text = SMOKE_SCENE.format(volume='file = "box.vdb"').replace(
        "density = 10.0", f"density = {BOX_DENSITY}"
    )
    (work / "box.toml").write_text(text, encoding="utf-8")
    return work / "box.toml"


def reference(scene: Path, out: Path) -> tuple[np.ndarray, str]:
    done = subprocess.run(
        [*VKVOL, "reference", str(scene), "--out", str(out)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    (exr,) = out.glob("*.exr")
    # `vkvol reference` ends with "vkvol: reference PATH (how it was made)".
    said = (done.stdout + done.stderr).strip().splitlines()
    how = said[-1].rsplit("(", 1)[-1].rstrip(")") if said else "unknown"
    return read_rgba(exr), how


def blender_spec(scene: Path, renders: list[dict[str, Any]]) -> dict[str, Any]:
    parsed = load_scene(scene)
    vdb = scene.parent / parsed.volume.file
    return {
        "vdb": str(vdb),
        "density": parsed.volume.density,
        "eye": list(parsed.camera.eye),
        "target": list(parsed.camera.target),
        "up": list(parsed.camera.up),
        "fov_y_deg": parsed.camera.fov_y_deg,
        "width": parsed.image.width,
        "height": parsed.image.height,
        "background": list(parsed.render.background[:3]),
        "threads": THREADS,
        "renders": renders,
    }


def blender(python: Path, spec: dict[str, Any], work: Path, name: str) -> tuple[dict, float]:
    """Run blender_render.py on `spec`: (its timings, the whole process's wall seconds)."""
    path = work / f"{name}.json"
    path.write_text(json.dumps(spec), encoding="utf-8")
    start = time.perf_counter()
    done = subprocess.run(
        [str(python), str(ROOT / "bench" / "blender_render.py"), str(path)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"Blender failed ({name}):\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1]), wall


def flip(ref: np.ndarray, exr: Path) -> float:
    return compare(ref, read_rgba(exr)).flip


def vkvol_call(scene: Path, out: Path) -> tuple[float, float]:
    """A whole `vkvol render` (wall s) and its GPU ms."""
    start = time.perf_counter()
    subprocess.run(
        [*VKVOL, "render", str(scene), "--out", str(out)], capture_output=True, check=True
    )
    wall = time.perf_counter() - start
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    return wall, float(manifest["images"][0]["gpu_ms"])


def first_within(
    python: Path, scene: Path, ref: np.ndarray, work: Path, biased: bool
) -> tuple[dict[str, Any], float, list[str], float]:
    """The cheapest setting of the ladder within BUDGET: (its render, its FLIP, the ladder, the
    wall seconds of its fresh Blender process)."""
    ladder = (
        [{"samples": 1, "biased": True, "step_rate": r} for r in STEP_RATES]
        if biased
        else [{"samples": s, "biased": False, "step_rate": 1.0} for s in DEFAULT_SAMPLES]
    )
    tried = []
    for setting in ladder:
        label = f"{'march' if biased else 'default'}-{setting['samples']}-{setting['step_rate']}"
        render = setting | {"out": str(work / f"{label}.exr")}
        _, wall = blender(python, blender_spec(scene, [render]), work, label)
        error = flip(ref, work / f"{label}.exr")
        tried.append(
            f"{setting['samples']} spp, step rate {setting['step_rate']:g}: FLIP {error:.4f}"
        )
        if error <= BUDGET:
            break
    return render, error, tried, wall


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bpy-python", type=Path, help="a Python with bpy 5.0.1")
    parser.add_argument("--runs", type=int, default=5, help="whole-process runs of each")
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "blender")
    args = parser.parse_args(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    python = bpy_python(out, args.bpy_python)
    lines = ["### vkvol against Blender's Cycles (bench/blender_compare.py)", ""]

    # Units and camera, on a homogeneous box.
    box = box_scene(out / "box")
    box_ref, box_how = reference(box, out / "box" / "ref")
    # Ray marching at a fine step and 16 samples: what is left is the geometry and the units.
    render = {"samples": 16, "biased": True, "step_rate": 0.25, "out": str(out / "box" / "b.exr")}
    blender(python, blender_spec(box, [render]), out / "box", "box")
    box_image = read_rgba(out / "box" / "b.exr")
    box_errors = compare(box_ref, box_image)
    lines += [
        f"Units and camera, checked on a homogeneous cube of density {BOX_DENSITY} (a 32³ "
        f"block of an OpenVDB grid, the same camera; Cycles ray marching at step rate 0.25 and "
        f"16 samples): Cycles' image against the box's reference "
        f"({box_how}) has mean FLIP {box_errors.flip:.4f}, mean "
        f"{box_image[..., :3].mean():.5f} against {box_ref[..., :3].mean():.5f}, largest "
        f"difference {box_errors.max_abs:.4f}.",
        "",
    ]

    smoke, _ = smoke_scenes(out / "smoke")
    work = out / "smoke"
    ref, how = reference(smoke, work / "ref")
    march, march_flip, march_tried, _ = first_within(python, smoke, ref, work, biased=True)
    default, default_flip, default_tried, default_wall = first_within(
        python, smoke, ref, work, biased=False
    )

    # Warm render times: renders in one process after the first (three for ray marching, two
    # for the slow default).
    warm = {}
    for label, setting, count in (("march", march, 3), ("default", default, 2)):
        renders = [setting | {"out": str(work / f"warm-{label}-{i}.exr")} for i in range(count)]
        timings, _ = blender(python, blender_spec(smoke, renders), work, f"warm-{label}")
        warm[label] = statistics.median(r["end"] - r["start"] for r in timings["renders"][1:])

    # Whole processes, interleaved: vkvol render and Cycles ray marching; the default's fresh
    # process is the one its ladder ended on (it takes minutes).
    vk_walls, vk_gpu, march_walls, default_walls = [], [], [], [default_wall]
    vkvol_call(smoke, work / "vk")  # warms the caches a first call fills
    vk_flip = flip(ref, work / "vk" / "vdb.exr")
    for _ in range(args.runs):
        wall, gpu = vkvol_call(smoke, work / "vk")
        vk_walls.append(wall)
        vk_gpu.append(gpu)
        _, wall = blender(python, blender_spec(smoke, [march]), work, "whole-march")
        march_walls.append(wall)

    med = statistics.median
    lines += [
        f"The 96³ OpenVDB smoke at 256×256, absorption, against its reference ({how}); "
        f"the budget is mean FLIP ≤ {BUDGET}. Cycles' ladders: ray marching "
        f"{'; '.join(march_tried)}; default {'; '.join(default_tried)}.",
        "",
        "| renderer | setting | mean FLIP | warm render ms | whole process s (median) |",
        "| --- | --- | ---: | ---: | ---: |",
        f"| vkvol (lavapipe) | compute, 24 steps | {vk_flip:.4f} | {med(vk_gpu):.1f} (GPU) "
        f"| {med(vk_walls):.3f} ({len(vk_walls)} runs) |",
        f"| Cycles, ray marching | 1 spp, step rate {march['step_rate']:g} | {march_flip:.4f} "
        f"| {warm['march'] * 1e3:.0f} | {med(march_walls):.3f} ({len(march_walls)} runs) |",
        f"| Cycles, default | {default['samples']} spp | {default_flip:.4f} "
        f"| {warm['default'] * 1e3:.0f} | {med(default_walls):.3f} ({len(default_walls)} runs) |",
        "",
        f"A whole `vkvol render` is **{med(march_walls) / med(vk_walls):.2f}×** faster than a "
        f"fresh Blender process ray marching, and {med(default_walls) / med(vk_walls):.1f}× "
        f"faster than one with the default integrator (target: 2× the fresh Blender process); "
        f"warm, vkvol's render is {warm['march'] * 1e3 / med(vk_gpu):.1f}× and "
        f"{warm['default'] * 1e3 / med(vk_gpu):.0f}× faster.",
    ]
    (out / "blender.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
