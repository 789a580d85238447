"""The cross-driver golden check: every example scene rendered on two Vulkan devices (one runner
process each), and each pair of images compared (mean FLIP, RMSE, max abs on linear HDR RGB).

    .venv/bin/python bench/golden.py --device-a NVIDIA --device-b llvmpipe [--out DIR]
        [--size N] [SCENE.toml ...]
    .venv/bin/python bench/golden.py --device-a NVIDIA --from-validate REPORT.json [--out DIR]

The second form, for a machine without lavapipe, turns `vkvol validate scenes/cases --json`
run on the GPU into the same golden.md: each case against its golden, rendered on lavapipe.

With both devices the same (the default: lavapipe twice) it checks that two runs agree, which
they must bit for bit. Writes DIR/golden.md and DIR/golden.json. Exit status 1 when a scene's
mean FLIP between the devices exceeds --flip (default 0.01), so bench/device.sh can report it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pipeline"))

from vkvol.files import read_rgba  # noqa: E402
from vkvol.job.build import build_job, write_job  # noqa: E402
from vkvol.job.manifest import read_manifest  # noqa: E402
from vkvol.job.stage import Stager  # noqa: E402
from vkvol.metrics import compare  # noqa: E402
from vkvol.runner import find_runner  # noqa: E402
from vkvol.scene import load_scene  # noqa: E402
from vkvol.sweep import merge_jobs  # noqa: E402


def _render(job: Path, out: Path, device: str) -> dict[str, Any]:
    command = [str(find_runner()), "render", str(job), "--out", str(out), "--device", device]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"the runner failed on {device}: {done.stderr.strip()}")
    manifest = read_manifest(out)
    manifest["process_s"] = time.perf_counter() - start
    return manifest


def from_validate(report: Path, out: Path, device: str) -> int:
    """golden.md from `vkvol validate scenes/cases --json FILE` run on `device`: each case's
    image against its golden, which lavapipe rendered (where only one driver is here)."""
    data = json.loads(report.read_text(encoding="utf-8"))
    lines = [
        f"Cross-driver golden check: scenes/cases rendered on {device}, each image against its "
        f"golden (rendered on lavapipe), with the case's own tolerances: "
        f"{data['cases_passed']} of {len(data['cases'])} cases pass.",
        "",
        "| case | status | mean FLIP | max abs | s |",
        "| --- | --- | ---: | ---: | ---: |",
    ]
    for case in data["cases"]:
        for image in case["images"] or [{"status": case["status"]}]:
            flip = image.get("mean_flip")
            max_abs = image.get("max_abs")
            lines.append(
                f"| `{case['case']}` | {image['status']} | "
                f"{'' if flip is None else f'{flip:.4g}'} | "
                f"{'' if max_abs is None else f'{max_abs:.3g}'} | {case['seconds']:.1f} |"
            )
    out.mkdir(parents=True, exist_ok=True)
    (out / "golden.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0 if data["cases_failed"] == 0 else 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenes", nargs="*", type=Path)
    parser.add_argument(
        "--from-validate",
        type=Path,
        metavar="JSON",
        help="only write golden.md from `vkvol validate --json` run on --device-a",
    )
    parser.add_argument("--device-a", default="llvmpipe")
    parser.add_argument("--device-b", default="llvmpipe")
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "golden")
    parser.add_argument("--size", type=int, help="render every scene at N x N instead")
    parser.add_argument("--flip", type=float, default=0.01, help="the largest mean FLIP allowed")
    args = parser.parse_args()
    if args.from_validate is not None:
        return from_validate(args.from_validate, args.out, args.device_a)
    scenes = args.scenes or sorted((ROOT / "scenes").glob("*.toml"))
    overrides = [f"image.width={args.size}", f"image.height={args.size}"] if args.size else []
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = []
    stager = Stager(args.out)
    for path in scenes:
        scene = load_scene(path, overrides)
        jobs.append(
            build_job(scene, path.stem, stager, origin=str(path), assets_dir=args.out / "assets")
        )
    write_job(merge_jobs(jobs), args.out)
    manifests = {}
    for label, device in (("a", args.device_a), ("b", args.device_b)):
        manifests[label] = _render(args.out / "job.json", args.out / label, device)
    names = {label: m["device"]["name"] for label, m in manifests.items()}
    rows = []
    for path in scenes:
        a = read_rgba(args.out / "a" / f"{path.stem}.exr")
        b = read_rgba(args.out / "b" / f"{path.stem}.exr")
        errors = compare(a, b, "hdr")
        times = {
            label: next(i["gpu_ms"] for i in m["images"] if i["name"] == path.stem)
            for label, m in manifests.items()
        }
        rows.append(
            {"scene": path.stem, "a_ms": times["a"], "b_ms": times["b"], **errors.as_dict()}
        )
    worst = max(r["flip"] for r in rows)
    lines = [
        f"Cross-driver golden check: A = {names['a']}, B = {names['b']}; every example scene, "
        f"B against A, mean FLIP bound {args.flip:g} (worst {worst:.4g}).",
        "",
        "| scene | A GPU ms | B GPU ms | B / A | mean FLIP | RMSE | max abs |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        ratio = r["b_ms"] / r["a_ms"] if r["a_ms"] > 0 else float("nan")
        lines.append(
            f"| `{r['scene']}` | {r['a_ms']:.2f} | {r['b_ms']:.2f} | {ratio:.1f} | "
            f"{r['flip']:.4g} | {r['rmse']:.3g} | {r['max_abs']:.3g} |"
        )
    (args.out / "golden.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (args.out / "golden.json").write_text(
        json.dumps({"devices": names, "rows": rows}, indent=2) + "\n", encoding="utf-8"
    )
    print("\n".join(lines))
    return 1 if worst > args.flip else 0


if __name__ == "__main__":
    raise SystemExit(main())
