"""Start-up of the runner, side by side in one run, interleaved (these machines drift):

1. `vkvol-runner --version` as built, against the same runner made to load OpenImageIO's
   dependency tree at start (LD_PRELOAD of vkvol-oiio.so: the libraries the runner linked
   before the formats moved into that module), and against another runner binary when one is
   given (`--baseline-runner`, e.g. a build of an earlier commit).

    .venv/bin/python bench/startup.py [--runs 21] [--baseline-runner PATH] [--out DIR]

Writes DIR/startup.md (copied into bench/RESULTS.md by hand). Not a test: only the ratios of
one run mean much on a shared machine.
"""

from __future__ import annotations

import argparse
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


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=21)
    parser.add_argument("--baseline-runner", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "startup")
    args = parser.parse_args(argv)
    lines = ["# Start-up", "", *version_startup(args.runs, args.baseline_runner)]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "startup.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
