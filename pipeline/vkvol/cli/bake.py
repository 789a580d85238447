"""`vkvol bake SCENE.toml --out DIR`: a scene's assets, content-addressed, listed in bake.json."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..bake import NOISE_CELLS, Asset, BakeError, bake_scene
from ..runner import RunnerNotFoundError
from ..runner.volume_files import VolumeFileError
from ..scene import SceneError, load_scene
from .common import EXIT_ENVIRONMENT, EXIT_SCENE, add_out, add_overrides, error


def add_parser(commands: Any) -> None:
    bake = commands.add_parser(
        "bake",
        help="precompute a scene's assets (ramps, volume gradients, max grids, noise)",
        description="Bake SCENE.toml's assets into DIR, each named by the hash of its inputs "
        "(an asset already there is not recomputed), and list them in DIR/bake.json.",
    )
    bake.add_argument("scene", type=Path, metavar="SCENE.toml")
    add_out(bake)
    add_overrides(bake)
    bake.add_argument(
        "--noise", action="store_true", help="also bake a tileable 64^3 Improved Noise texture"
    )
    bake.add_argument(
        "--noise-cells",
        type=int,
        metavar="N",
        help=f"with --noise: lattice cells across the texture, its period, a divisor of 256 "
        f"(default {NOISE_CELLS})",
    )
    bake.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.noise_cells is not None and not args.noise:
        error("--noise-cells is only for --noise")
        return EXIT_SCENE
    try:
        scene = load_scene(args.scene, args.overrides)
    except SceneError as problem:
        error(str(problem))
        return EXIT_SCENE

    def report(asset: Asset) -> None:
        state = "cached" if asset.cached else "baked "
        print(f"vkvol: {state} {asset.kind:<8} {args.out / asset.file}", file=sys.stdout)

    try:
        result = bake_scene(
            scene,
            args.out,
            scene_path=args.scene,
            overrides=args.overrides,
            noise=args.noise,
            noise_cells=NOISE_CELLS if args.noise_cells is None else args.noise_cells,
            report=report,
        )
    except BakeError as problem:
        error(f"{args.scene}: {problem}")
        return EXIT_SCENE
    except VolumeFileError as problem:
        volume_file = json.dumps(str(getattr(scene.volume, "file", "")))
        error(f"{args.scene}: volume.file = {volume_file}: {problem}")
        return EXIT_SCENE
    except RunnerNotFoundError as problem:
        error(f"{args.scene}: volume.file: reading it needs the runner: {problem}")
        return EXIT_ENVIRONMENT
    except OSError as problem:
        error(f"cannot bake into {args.out}: {problem}")
        return EXIT_ENVIRONMENT
    if not result.assets:
        print(f"vkvol: {args.scene} has no assets to bake (a {scene.volume.kind} volume)")
    state = "written" if result.manifest_written else "unchanged"
    print(f"  bake.json: {result.manifest_path} ({state})", file=sys.stdout)
    return 0
