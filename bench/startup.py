"""Start-up of the runner, side by side in one run, interleaved (these machines drift):

1. `vkvol-runner --version` as built, against the same runner made to load OpenImageIO's
   dependency tree at start (LD_PRELOAD of vkvol-oiio.so: the libraries the runner linked
   before the formats moved into that module), and against another runner binary when one is
   given (`--baseline-runner`, e.g. a build of an earlier commit);
2. a whole `vkvol render` call, a fresh process each time: a 96^3 OpenVDB smoke (written here
   with OpenVDB's Python bindings, Debian's python3-openvdb) at 256x256, absorption only,
   24 steps, and the same voxels as a raw file; as built, and with the pipeline and runner of
   another checkout when one is given (`--baseline-tree DIR`: its `pipeline/` on PYTHONPATH,
   its `build/runner/vkvol-runner`), with the parts of a call timed apart (`vkvol render --help`:
   the CLI's imports and parser; the runner's render alone).

    .venv/bin/python bench/startup.py [--runs 21] [--baseline-runner PATH]
        [--baseline-tree DIR] [--out DIR]

Writes DIR/startup.md (copied into bench/RESULTS.md by hand). Not a test: only the ratios of
one run mean much on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pipeline"))

from vkvol.runner import find_runner  # noqa: E402


def timed(command: Sequence[str | Path], env: dict[str, str] | None = None) -> float:
    start = time.perf_counter()
    subprocess.run([str(part) for part in command], env=env, capture_output=True, check=True)
    return time.perf_counter() - start


def shared_libraries(command: Sequence[str | Path], env: dict[str, str] | None = None) -> int:
    """How many shared libraries the dynamic loader opens for `command` (LD_DEBUG=files)."""
    done = subprocess.run(
        [str(part) for part in command],
        env={**(env or os.environ), "LD_DEBUG": "files"},
        capture_output=True,
        text=True,
        check=True,
    )
    return sum("generating link map" in line for line in done.stderr.splitlines())


def version_startup(runs: int, baseline: Path | None) -> list[str]:
    runner = find_runner()
    module = runner.parent / "vkvol-oiio.so"
    variants: dict[str, tuple[list[str | Path], dict[str, str] | None]] = {
        "as built": ([runner, "--version"], None),
    }
    if module.is_file():
        preload = {**os.environ, "LD_PRELOAD": str(module)}
        variants["OpenImageIO's tree loaded at start (LD_PRELOAD of the module)"] = (
            [runner, "--version"],
            preload,
        )
    if baseline is not None:
        variants[f"baseline {baseline}"] = ([baseline, "--version"], None)
    times: dict[str, list[float]] = {name: [] for name in variants}
    for command, env in variants.values():  # warm the page cache
        timed(command, env)
    for _ in range(runs):
        for name, (command, env) in variants.items():
            times[name].append(timed(command, env))
    base = statistics.median(times["as built"])
    lines = [
        f"`vkvol-runner --version`, {runs} runs each, interleaved; median (least):",
        "",
        "| runner | shared libraries | median ms | least ms | against as built |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name, (command, env) in variants.items():
        median = statistics.median(times[name])
        lines.append(
            f"| {name} | {shared_libraries(command, env)} | {median * 1e3:.1f} | "
            f"{min(times[name]) * 1e3:.1f} | {median / base:.1f}× |"
        )
    return lines


SMOKE_SCENE = """[camera]
eye = [0.0, 0.35, 3.4]
target = [0.0, 0.05, 0.0]
fov_y_deg = 40.0

[image]
width = 256
height = 256

[volume]
kind = "texture"
{volume}
density = 10.0

[render]
steps = 24
mode = "absorption"
"""


def smoke_scenes(work: Path) -> tuple[Path, Path]:
    """The 96^3 smoke as an OpenVDB file without bounds (they come from the file) and as raw
    f32 voxels with the bounds the runner reads from that file."""
    import numpy as np

    work.mkdir(parents=True, exist_ok=True)
    n, side = 96, 64
    puff = np.fromfile(ROOT / "scenes" / "data" / "smoke64.raw", np.uint8).reshape(side, side, side)
    # Trilinear resampling of the 64^3 puff to 96^3, (z, y, x).
    x = np.linspace(0.0, side - 1.0, n)
    lo = np.floor(x).astype(int)
    hi = np.minimum(lo + 1, side - 1)
    f = x - lo
    v = puff.astype(np.float32) / 255.0
    v = v[lo] * (1 - f)[:, None, None] + v[hi] * f[:, None, None]
    v = v[:, lo] * (1 - f)[None, :, None] + v[:, hi] * f[None, :, None]
    v = v[:, :, lo] * (1 - f)[None, None, :] + v[:, :, hi] * f[None, None, :]
    v[v < 1e-3] = 0.0
    np.save(work / "smoke.npy", np.ascontiguousarray(v.transpose(2, 1, 0), dtype=np.float32))
    voxel = 2.0 / n
    spec = {
        "index_origin": [0, 0, 0],
        "index_to_world": [
            [voxel, 0, 0, 0], [0, voxel, 0, 0], [0, 0, voxel, 0],
            [-1 + voxel / 2, -1 + voxel / 2, -1 + voxel / 2, 1],
        ],
    }  # fmt: skip
    (work / "smoke.json").write_text(json.dumps(spec), encoding="utf-8")
    vdb = work / "smoke96.vdb"
    subprocess.run(
        ["/usr/bin/python3", str(ROOT / "tests" / "tools" / "write_vdb_grid.py"), str(vdb),
         str(work / "smoke.npy"), str(work / "smoke.json")],
        check=True,
    )  # fmt: skip
    raw = work / "smoke96.raw"
    info = json.loads(
        subprocess.run(
            [str(find_runner()), "volume-info", str(vdb), "--f32", str(raw)],
            capture_output=True, text=True, check=True,
        ).stdout
    )  # fmt: skip
    (work / "vdb.toml").write_text(
        SMOKE_SCENE.format(volume='file = "smoke96.vdb"'), encoding="utf-8"
    )
    (work / "raw.toml").write_text(
        SMOKE_SCENE.format(
            volume=f'file = "smoke96.raw"\ndims = {info["dims"]}\ntype = "f32"\n'
            f"bounds = {info['world_bounds']}"
        ),
        encoding="utf-8",
    )
    return work / "vdb.toml", work / "raw.toml"


def whole_call(runs: int, work: Path, baseline: Path | None) -> list[str]:
    vdb, raw = smoke_scenes(work)
    python = sys.executable
    trees = {"as built": (ROOT / "pipeline", find_runner())}
    if baseline is not None:
        trees[f"baseline {baseline}"] = (baseline / "pipeline", baseline / "build" / "runner" /
                                         "vkvol-runner")  # fmt: skip
    variants: dict[str, tuple[list[str | Path], dict[str, str]]] = {}
    for tree, (pipeline, runner) in trees.items():
        env = {**os.environ, "PYTHONPATH": str(pipeline), "VKVOL_RUNNER": str(runner)}
        for label, scene in (("OpenVDB", vdb), ("raw", raw)):
            out = work / f"out-{len(variants)}"
            variants[f"{tree}: `vkvol render`, {label}"] = (
                [python, "-m", "vkvol", "render", scene, "--out", out, "--overwrite"],
                env,
            )
        # What the CLI loads for `render` before it does anything: its imports and its parser.
        variants[f"{tree}: `vkvol render --help`"] = (
            [python, "-m", "vkvol", "render", "--help"],
            env,
        )
        variants[f"{tree}: the runner's render alone, OpenVDB"] = (
            [runner, "render", work / "out-job-vdb" / "job.json", "--out", work / "out-r"],
            env,
        )
    # The job the runner renders alone: the one `vkvol render` wrote, kept apart.
    subprocess.run([python, "-m", "vkvol", "render", vdb, "--out", work / "out-job-vdb"],
                   env={**os.environ, "PYTHONPATH": str(ROOT / "pipeline")},
                   capture_output=True, check=True)  # fmt: skip
    times: dict[str, list[float]] = {name: [] for name in variants}
    for command, env in variants.values():  # warm the caches (SPIR-V, volume-info, files)
        timed(command, env)
    for _ in range(runs):
        for name, (command, env) in variants.items():
            times[name].append(timed(command, env))
    lines = [
        "",
        f"A whole call, a fresh process each time, {runs} runs each, interleaved, warm caches; "
        "the 96³ smoke at 256×256, absorption, 24 steps:",
        "",
        "| call | median ms | least ms |",
        "| --- | ---: | ---: |",
    ]
    for name, spent in times.items():
        lines.append(f"| {name} | {statistics.median(spent) * 1e3:.0f} | {min(spent) * 1e3:.0f} |")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=21)
    parser.add_argument("--baseline-runner", type=Path, default=None)
    parser.add_argument("--baseline-tree", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "startup")
    args = parser.parse_args(argv)
    lines = ["# Start-up", "", *version_startup(args.runs, args.baseline_runner)]
    lines += whole_call(max(5, args.runs // 3), args.out / "smoke", args.baseline_tree)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "startup.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
