"""`vkvol render SCENE.toml --out DIR`: one scene rendered to EXR, PNG and a manifest."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from ..job.build import ASSETS_DIR, build_job, write_job
from ..runner import RenderResult, images_in, run_render
from ..scene import load_scene
from .common import (
    EXIT_ENVIRONMENT,
    PIPELINE_ERRORS,
    add_device_options,
    add_out,
    add_overrides,
    error,
    failure,
)


def add_parser(commands: Any) -> None:
    render = commands.add_parser(
        "render",
        help="render a scene to EXR + PNG + manifest",
        description="Render SCENE.toml with vkvol-runner into DIR/NAME.exr, DIR/NAME.png and "
        "DIR/manifest.json, NAME being the scene file's stem.",
    )
    render.add_argument("scene", type=Path, metavar="SCENE.toml")
    add_out(render)
    add_overrides(render)
    add_device_options(render)
    render.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    result = render_scene(args.scene, args.out, args.overrides, args.validation, args.device)
    if isinstance(result, int):
        return result
    report(result.manifest, result.manifest_path, args.out, sys.stdout)
    return 0


def report(manifest: dict[str, Any], manifest_path: Path, out_dir: Path, stream: TextIO) -> None:
    device = manifest.get("device", {})
    device_name = device.get("name", "unknown device") if isinstance(device, dict) else "?"
    for image in images_in(manifest):
        name = image.get("name", "?")
        gpu_ms = image.get("gpu_ms")
        timing = f"{gpu_ms:.3f} ms GPU" if isinstance(gpu_ms, int | float) else "no GPU time"
        size = f"{image.get('width', '?')}x{image.get('height', '?')}"
        print(f"vkvol: rendered {name} ({size}) in {timing} on {device_name}", file=stream)
        for label in ("exr", "png"):
            where = image.get(label)
            if isinstance(where, str):
                path = Path(where)
                print(
                    f"  {label}:      {path if path.is_absolute() else out_dir / path}", file=stream
                )
    print(f"  manifest: {manifest_path}", file=stream)


def render_scene(
    scene_path: Path,
    out: Path,
    overrides: Sequence[str],
    validation: bool,
    device: str | None,
) -> RenderResult | int:
    """Render one scene into `out`: the runner's result, or the exit status of a failure (its
    errors written to stderr)."""
    try:
        scene = load_scene(scene_path, overrides)
        job = build_job(scene, scene_path.stem, origin=str(scene_path), assets_dir=out / ASSETS_DIR)
    except PIPELINE_ERRORS as problem:
        return failure(problem, scene_path)
    except OSError as problem:
        error(f"cannot bake the assets into {out / ASSETS_DIR}: {problem}")
        return EXIT_ENVIRONMENT
    try:
        job_path = write_job(job, out)
    except OSError as problem:
        error(f"cannot write the job to {out}: {problem}")
        return EXIT_ENVIRONMENT
    try:
        result = run_render(job_path, out, validation=validation, device=device)
    except PIPELINE_ERRORS as problem:
        return failure(problem, scene_path)
    if result.stderr:  # warnings of a successful run are still worth seeing
        sys.stderr.write(result.stderr if result.stderr.endswith("\n") else result.stderr + "\n")
    return result
