"""`vkvol preview SCENE.toml`: a live window on the scene (the runner's vkvol-preview), rebuilt
within a second when the scene file, a GLSL file of the user's or a shader of vkvol's own is
saved. A scene that no longer loads is shown in the window as its error, the last good frame
staying up until the file is fixed."""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..job.build import ASSETS_DIR, build_job, write_job
from ..job.stage import StageError, Stager
from ..runner import find_runner
from ..scene import load_scene
from .common import EXIT_ENVIRONMENT, PIPELINE_ERRORS, add_overrides, error, failure

POLL_S = 0.2  # how often the watched files' modification times are read


def add_parser(commands: Any) -> None:
    preview = commands.add_parser(
        "preview",
        help="a live window on a scene that reloads as it is edited",
        description="Open a window that renders SCENE.toml with vkvol's shaders and runner "
        "core, live: the mouse orbits (left), pans (right) and zooms (wheel); +/- change the "
        "steps, [/] the density, space plays time, q quits. Saving the scene or a shader "
        "reloads it.",
    )
    preview.add_argument("scene", type=Path, metavar="SCENE.toml")
    preview.add_argument(
        "--out", type=Path, metavar="DIR", help="where the job is staged (default: a temp folder)"
    )
    add_overrides(preview)
    preview.add_argument(
        "--validation", action="store_true", help="enable the Vulkan validation layers"
    )
    preview.add_argument("--device", metavar="SEL", help="which Vulkan device renders")
    preview.set_defaults(run=run)


def stage(scene_path: Path, overrides: Sequence[str], out: Path) -> tuple[Path, list[Path]]:
    """The scene built into `out/job.json`, and the files it was made from (to watch)."""
    scene = load_scene(scene_path, overrides)
    stager = Stager(out)
    job = build_job(
        scene, scene_path.stem, stager, origin=str(scene_path), assets_dir=out / ASSETS_DIR
    )
    return write_job(job, out), [scene_path.absolute(), *stager.originals()]


def modified(files: Sequence[Path]) -> dict[Path, float]:
    times = {}
    for path in files:
        try:
            times[path] = path.stat().st_mtime
        except OSError:
            times[path] = -1.0
    return times


def run(args: argparse.Namespace) -> int:
    out = args.out or Path(tempfile.mkdtemp(prefix="vkvol-preview-"))
    try:
        job_path, watched = stage(args.scene, args.overrides, out)
    except PIPELINE_ERRORS as problem:
        return failure(problem, args.scene)
    except (StageError, OSError) as problem:
        error(f"cannot stage {args.scene} into {out}: {problem}")
        return EXIT_ENVIRONMENT
    preview = find_runner().parent / "vkvol-preview"
    if not preview.is_file():
        error(f"{preview} is not built: the build needs GLFW 3.3 (Debian: libglfw3-dev)")
        return EXIT_ENVIRONMENT
    command = [str(preview), str(job_path)]
    command += ["--validation"] if args.validation else []
    command += ["--device", args.device] if args.device else []
    window = subprocess.Popen(command, stdin=subprocess.PIPE, text=True)
    assert window.stdin is not None
    seen = modified(watched)

    def send(**message: Any) -> None:
        try:
            window.stdin.write(json.dumps(message) + "\n")
            window.stdin.flush()
        except OSError:
            pass  # the window has closed; its exit status follows

    try:
        while window.poll() is None:
            time.sleep(POLL_S)
            now = modified(watched)
            if now == seen:
                continue
            seen = now
            try:
                job_path, watched = stage(args.scene, args.overrides, out)
                seen = modified(watched)
                send(cmd="reload", job=str(job_path))
            except PIPELINE_ERRORS as problem:
                send(cmd="error", message=str(problem))
            except (StageError, OSError) as problem:
                send(cmd="error", message=f"cannot stage {args.scene}: {problem}")
    except KeyboardInterrupt:
        send(cmd="quit")
    return window.wait()
