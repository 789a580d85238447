"""`vkvol reference SCENE.toml --out DIR`: a scene's exact (closed-form or converged fp64) image."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..cpu.closed_form import NoClosedFormError
from ..cpu.converge import WorkerDied
from ..cpu.reference import write_reference
from ..scene import SceneError, load_scene
from .common import EXIT_ENVIRONMENT, EXIT_SCENE, add_out, add_overrides, error, unwritable_folder


def add_parser(commands: Any) -> None:
    reference = commands.add_parser(
        "reference",
        help="write a scene's fp64 reference image (exact where there is a closed form)",
        description="Write DIR/NAME.exr, the scene's image in fp64 from the scene conventions, "
        "as the runner would write it (render.mode): exact for the homogeneous box, the "
        "analytic media and a texture without a ramp, unlit; else the fp64 integration.",
    )
    reference.add_argument("scene", type=Path, metavar="SCENE.toml")
    add_out(reference)
    add_overrides(reference)
    reference.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    try:
        scene = load_scene(args.scene, args.overrides)
    except SceneError as problem:
        error(str(problem))
        return EXIT_SCENE
    if (why := unwritable_folder(args.out)) is not None:
        error(why)
        return EXIT_ENVIRONMENT
    path = args.out / f"{args.scene.stem}.exr"
    try:
        how = write_reference(scene, path)
    except SceneError as problem:
        error(str(problem))
        return EXIT_SCENE
    except NoClosedFormError as problem:
        error(f"{args.scene}: {problem}")
        return EXIT_SCENE
    except WorkerDied as problem:
        error(str(problem))
        return EXIT_ENVIRONMENT
    except OSError as problem:
        error(f"cannot write {path}: {problem.strerror or problem}")
        return EXIT_ENVIRONMENT
    print(f"vkvol: reference {path} ({how})")
    return 0
