"""`vkvol render SCENE.toml --out DIR`: one scene rendered to EXR, PNG and a manifest."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from ..files import LockHeld, exclusive_lock
from ..job.build import ASSETS_DIR, build_job, write_job
from ..job.manifest import Manifest
from ..job.precheck import check_fits_before_staging
from ..job.stage import StageError, Stager
from ..runner import RenderResult, run_render
from ..scene import Scene, load_scene
from .common import (
    EXIT_ENVIRONMENT,
    PIPELINE_ERRORS,
    Interrupted,
    add_device_options,
    add_out,
    add_overrides,
    error,
    failure,
    report_not_finite,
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
    render.add_argument(
        "--overwrite",
        action="store_true",
        help="render into a folder that holds a sweep, replacing its job.json and manifest.json",
    )
    add_overrides(render)
    add_device_options(render)
    render.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    result = render_scene(
        args.scene,
        args.out,
        args.overrides,
        args.validation,
        args.device,
        args.timeout,
        overwrite=args.overwrite,
    )
    if isinstance(result, int):
        return result
    report(result.manifest, result.manifest_path, args.out, sys.stdout)
    return report_not_finite(result.manifest, args.strict)


def report(manifest: Manifest, manifest_path: Path, out_dir: Path, stream: TextIO) -> None:
    for image in manifest.images:
        print(
            f"vkvol: rendered {image.name} ({image.width}x{image.height}) in "
            f"{image.gpu_ms:.3f} ms GPU on {manifest.device.name}",
            file=stream,
        )
        print(f"  exr:      {out_dir / image.exr}", file=stream)
        print(f"  png:      {out_dir / image.png}", file=stream)
    print(f"  manifest: {manifest_path}", file=stream)


def render_scene(
    scene_path: Path,
    out: Path,
    overrides: Sequence[str],
    validation: bool,
    device: str | None,
    timeout: float | None = None,
    *,
    overwrite: bool = False,
) -> RenderResult | int:
    """Render one scene into `out`: the runner's result, or the exit status of a failure (its
    errors written to stderr). The folder is locked as a sweep locks it, and a sweep's folder
    is refused unless `overwrite`."""
    try:
        scene = load_scene(scene_path, overrides)
    except PIPELINE_ERRORS as problem:
        return failure(problem, scene_path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with exclusive_lock(out, wait=False):
            if not overwrite and _holds_a_sweep(out):
                error(
                    f"{out} holds a sweep (its manifest.json lists points): render into another "
                    "folder, or pass --overwrite to replace its job.json and manifest.json"
                )
                return EXIT_ENVIRONMENT
            return _render_locked(scene, scene_path, out, validation, device, timeout)
    except LockHeld:
        error(
            f"another vkvol process is writing into {out} (a sweep or a render holds its "
            "lock); wait for it, or render into another folder"
        )
        return EXIT_ENVIRONMENT
    except OSError as problem:
        error(f"cannot render into {out}: {problem}")
        return EXIT_ENVIRONMENT


def _holds_a_sweep(out: Path) -> bool:
    try:
        manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(manifest, dict) and "points" in manifest


def _render_locked(
    scene: Scene,
    scene_path: Path,
    out: Path,
    validation: bool,
    device: str | None,
    timeout: float | None,
) -> RenderResult | int:
    stager = Stager(out)
    try:
        check_fits_before_staging(
            scene, scene_path.stem, out, device=device, assets_dir=out / ASSETS_DIR
        )
        job = build_job(
            scene, scene_path.stem, stager, origin=str(scene_path), assets_dir=out / ASSETS_DIR
        )
    except PIPELINE_ERRORS as problem:
        return failure(problem, scene_path)
    except StageError as problem:
        error(f"cannot stage the job's files into {stager.store}: {problem}")
        return EXIT_ENVIRONMENT
    except OSError as problem:
        error(f"cannot bake the assets into {out / ASSETS_DIR}: {problem}")
        return EXIT_ENVIRONMENT
    try:
        job_path = write_job(job, out)
    except OSError as problem:
        error(f"cannot write the job to {out}: {problem}")
        return EXIT_ENVIRONMENT
    try:
        result = run_render(
            job_path,
            out,
            validation=validation,
            device=device,
            names=stager.original_names,
            timeout=timeout,
        )
    except PIPELINE_ERRORS as problem:
        return failure(problem, scene_path)
    except KeyboardInterrupt:  # run_render has stopped and reaped the runner
        raise Interrupted(
            f"vkvol-runner was stopped before it finished rendering {scene_path} into {out}"
        ) from None
    if result.stderr:  # warnings of a successful run are still worth seeing
        sys.stderr.write(result.stderr if result.stderr.endswith("\n") else result.stderr + "\n")
    return result
