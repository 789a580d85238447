"""`vkvol gallery --out DIR [SCENE.toml ...]`: every scene's picture and a markdown index."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

from ..files import copy_file, write_text
from ..report.gallery import INDEX_NAME, GalleryEntry, default_scenes, index_page
from ..runner import RenderResult
from .common import (
    EXIT_ENVIRONMENT,
    EXIT_SCENE,
    add_device_options,
    add_out,
    error,
    report_not_finite,
)
from .render import render_scene


def add_parser(commands: Any) -> None:
    gallery = commands.add_parser(
        "gallery",
        help="render every example scene into DIR/NAME.png and a DIR/index.md of them",
        description="Render each SCENE.toml (default: every scene in the checkout's scenes/ "
        "folder) at its own size, and write DIR/NAME.png for each and DIR/index.md, a markdown "
        "table of the scenes, their pictures, techniques, sizes and GPU times.",
    )
    gallery.add_argument("scenes", type=Path, nargs="*", metavar="SCENE.toml")
    add_out(gallery)
    add_device_options(gallery)
    gallery.set_defaults(run=run)


def _unique_names(scenes: list[Path]) -> bool:
    names: dict[str, Path] = {}
    for path in scenes:
        if path.stem in names:
            error(f"{path} and {names[path.stem]} would both be {path.stem}.png")
            return False
        names[path.stem] = path
    return True


def _entry(path: Path, result: RenderResult) -> GalleryEntry:
    (image,) = result.manifest.images
    return GalleryEntry(path.stem, image.technique, image.width, image.height, image.gpu_ms)


def run(args: argparse.Namespace) -> int:
    scenes = list(args.scenes) or default_scenes()
    if not scenes:
        error("no scenes to render")
        return EXIT_SCENE
    if not _unique_names(scenes):
        return EXIT_SCENE
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as problem:
        error(f"cannot write the gallery to {args.out}: {problem}")
        return EXIT_ENVIRONMENT
    entries: list[GalleryEntry] = []
    device: str | None = None
    failed = 0
    with tempfile.TemporaryDirectory(prefix="vkvol-gallery-") as work:
        for path in scenes:
            out = Path(work) / path.stem
            result = render_scene(path, out, [], args.validation, args.device, args.timeout)
            if isinstance(result, int):
                failed = failed or result
                continue
            failed = failed or report_not_finite(result.manifest, args.strict)
            (image,) = result.manifest.images
            target = args.out / f"{path.stem}.png"
            try:
                copy_file(out / image.png, target)
            except OSError as problem:
                error(f"cannot write {target}: {problem}")
                return EXIT_ENVIRONMENT
            entry = _entry(path, result)
            entries.append(entry)
            device = result.manifest.device.name
            timing = f"{entry.gpu_ms:.1f} ms GPU"
            print(f"vkvol: {target} ({entry.width}x{entry.height}, {timing})", file=sys.stdout)
    if failed:
        error(
            f"{len(scenes) - len(entries)} of {len(scenes)} scenes failed; "
            f"{args.out / INDEX_NAME} is not written"
        )
        return failed
    index = args.out / INDEX_NAME
    try:
        write_text(index, index_page(entries, device, args.validation))
    except OSError as problem:
        error(f"cannot write {index}: {problem}")
        return EXIT_ENVIRONMENT
    print(f"  index: {index}", file=sys.stdout)
    return 0
