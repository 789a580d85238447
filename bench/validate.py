"""Compile-and-validate throughput of `vkvol-runner validate` (what `vkvol validate` runs)
against one `glslangValidator -V` and one `spirv-val` process per file, side by side in one run,
on a generated tree: each passing shader of tests/data/shader_tree (every Vulkan stage) in
--variants variants (a constant changed, so that no two files are one module).

- baseline: glslangValidator then spirv-val for each file, two files at a time (2 cores);
- cold: `vkvol-runner validate --no-cache`, every file compiled;
- warm: with a SPIR-V cache that a first run filled.

    .venv/bin/python bench/validate.py [--variants 15] [--rounds 3] [--out bench/out/validate]

Writes DIR/validate.md (copied into bench/RESULTS.md by hand). Not a test: only the ratios of
one run mean much on a shared machine. Each time is the median of --rounds runs.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / "tests" / "data" / "shader_tree"
RUNNER = ROOT / "build" / "runner" / "vkvol-runner"
TARGET_ENV = "vulkan1.2"


def generate(out: Path, variants: int) -> list[Path]:
    """Each passing stage file of the test tree in `variants` variants, beside copies of the
    files they include."""
    tree = out / "tree"
    shutil.rmtree(tree, ignore_errors=True)
    shutil.copytree(TREE / "common", tree / "common")
    files = []
    for source in sorted((TREE / "pass").iterdir()):
        if source.suffix == ".glsl" and source.name.count(".") == 1:
            shutil.copy(source, tree / source.name)  # an include
            continue
        lines = source.read_text(encoding="utf-8").splitlines()
        for k in range(variants):
            # After #version and the #extension lines: a constant that changes the module.
            at = max(i for i, line in enumerate(lines) if line.startswith(("#version", "#ext")))
            text = [*lines[: at + 1], f"const float kVariant{k} = {k}.5;", *lines[at + 1 :]]
            name = source.name.replace(".", f"-{k}.", 1)
            target = tree / name
            target.write_text("\n".join(text) + "\n", encoding="utf-8")
            files.append(target)
    return files


def baseline_one(shader: Path, scratch: Path) -> bool:
    module = scratch / f"{shader.name}.spv"
    compiled = subprocess.run(
        ["glslangValidator", "-V", "--target-env", TARGET_ENV, f"-I{shader.parent / 'common'}",
         str(shader), "-o", str(module)],
        capture_output=True, check=False,
    )  # fmt: skip
    if compiled.returncode != 0:
        return False
    valid = subprocess.run(
        ["spirv-val", "--target-env", TARGET_ENV, str(module)], capture_output=True, check=False
    )
    return valid.returncode == 0


def baseline(files: list[Path], scratch: Path) -> float:
    scratch.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    with ThreadPoolExecutor(2) as pool:
        verdicts = list(pool.map(lambda f: baseline_one(f, scratch), files))
    seconds = time.perf_counter() - started
    if not all(verdicts):
        raise SystemExit("a generated shader failed glslangValidator or spirv-val")
    return seconds


def runner(files: list[Path], *options: str) -> float:
    started = time.perf_counter()
    done = subprocess.run(
        [str(RUNNER), "validate", "--target-env", TARGET_ENV, "-I", str(files[0].parent / "common"),
         *options, "--", *map(str, files)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    seconds = time.perf_counter() - started
    if done.returncode != 0 or done.stdout.count('"status":"pass"') != len(files):
        raise SystemExit(f"vkvol-runner validate did not pass every file:\n{done.stderr}")
    return seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--variants", type=int, default=15)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "validate")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    files = generate(args.out, args.variants)
    cache = args.out / "cache"
    times: dict[str, list[float]] = {"baseline": [], "cold": [], "warm": []}
    for _ in range(args.rounds):  # interleaved, so that a slow moment hits each alike
        times["baseline"].append(baseline(files, args.out / "baseline"))
        times["cold"].append(runner(files, "--no-cache"))
        shutil.rmtree(cache, ignore_errors=True)
        runner(files, "--cache-dir", str(cache))  # fills the cache
        times["warm"].append(runner(files, "--cache-dir", str(cache)))
    median = {k: statistics.median(v) for k, v in times.items()}
    startup = statistics.median(
        _timed([str(RUNNER), "--version"]) for _ in range(max(3, args.rounds))
    )
    lines = [
        f"## Shader validation throughput ({len(files)} files, every Vulkan stage, "
        f"{TARGET_ENV}, 2 cores, median of {args.rounds})",
        "",
        "| run | seconds | files/s | speed-up |",
        "| --- | ---: | ---: | ---: |",
    ]
    for name, label in (
        ("baseline", "glslangValidator + spirv-val per file, 2 at a time"),
        ("cold", "vkvol-runner validate, no cache"),
        ("warm", "vkvol-runner validate, warm SPIR-V cache"),
    ):
        seconds = median[name]
        lines.append(
            f"| {label} | {seconds:.2f} | {len(files) / seconds:.0f} "
            f"| {median['baseline'] / seconds:.1f}x |"
        )
    lines += ["", f"vkvol-runner --version (its start-up): {startup:.2f} s."]
    (args.out / "validate.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


def _timed(command: list[str]) -> float:
    started = time.perf_counter()
    subprocess.run(command, capture_output=True, check=True)
    return time.perf_counter() - started


if __name__ == "__main__":
    sys.exit(main())
