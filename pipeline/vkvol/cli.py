"""The `vkvol` command line.

vkvol render SCENE.toml --out DIR [--set KEY=VALUE ...] [--validation] [--device SEL]
vkvol bake SCENE.toml --out DIR [--set KEY=VALUE ...] [--noise [--noise-cells N]]
vkvol gallery --out DIR [SCENE.toml ...] [--validation] [--device SEL]
vkvol sweep SCENE.toml --out DIR [--param KEY=V1,V2,... | KEY=START:STOP:COUNT ...] [--zip]
            [--repeat N] [--budget METRIC=VALUE] [--set KEY=VALUE ...]
vkvol reference SCENE.toml --out DIR
vkvol stability --out DIR
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

from . import __version__
from .bake import NOISE_CELLS, Asset, BakeError, bake_scene
from .gallery import INDEX_NAME, GalleryEntry, default_scenes, index_page
from .job import ASSETS_DIR, build_job, write_job
from .reference import NoClosedFormError, write_reference
from .runner import (
    RenderResult,
    RunnerError,
    RunnerNotFoundError,
    find_runner,
    images_in,
    run_render,
)
from .scene import SceneError, load_scene
from .stability import ProbeError, report_markdown, run_suites
from .sweep_run import SweepInterrupted, config_from, run_sweep
from .volume_files import VolumeFileError

__all__ = ["EXIT_ENVIRONMENT", "EXIT_SCENE", "build_parser", "main"]

EXIT_SCENE = 2  # the scene (or a --set) is invalid
EXIT_ENVIRONMENT = 1  # no runner, cannot write the output folder


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vkvol", description="Render and test Vulkan GLSL volume shaders."
    )
    parser.add_argument("--version", action="version", version=f"vkvol {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    render = commands.add_parser(
        "render",
        help="render a scene to EXR + PNG + manifest",
        description="Render SCENE.toml with vkvol-runner into DIR/NAME.exr, DIR/NAME.png and "
        "DIR/manifest.json, NAME being the scene file's stem.",
    )
    render.add_argument("scene", type=Path, metavar="SCENE.toml")
    _add_out(render)
    _add_overrides(render)
    _add_device_options(render)

    bake = commands.add_parser(
        "bake",
        help="precompute a scene's assets (ramps, volume gradients, max grids, noise)",
        description="Bake SCENE.toml's assets into DIR, each named by the hash of its inputs "
        "(an asset already there is not recomputed), and list them in DIR/bake.json.",
    )
    bake.add_argument("scene", type=Path, metavar="SCENE.toml")
    _add_out(bake)
    _add_overrides(bake)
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

    gallery = commands.add_parser(
        "gallery",
        help="render every example scene into DIR/NAME.png and a DIR/index.md of them",
        description="Render each SCENE.toml (default: every scene in the checkout's scenes/ "
        "folder) at its own size, and write DIR/NAME.png for each and DIR/index.md, a markdown "
        "table of the scenes, their pictures, techniques, sizes and GPU times.",
    )
    gallery.add_argument("scenes", type=Path, nargs="*", metavar="SCENE.toml")
    _add_out(gallery)
    _add_device_options(gallery)

    reference = commands.add_parser(
        "reference",
        help="write the exact (closed-form, fp64) image of an analytic scene",
        description="Write DIR/NAME.exr, the exact image of a homogeneous-box or analytic scene "
        "in fp64 from the scene conventions, as the runner would write it (render.mode).",
    )
    reference.add_argument("scene", type=Path, metavar="SCENE.toml")
    _add_out(reference)
    _add_overrides(reference)

    sweep = commands.add_parser(
        "sweep",
        help="render a parameter sweep and report its speed against its error",
        description="Render every point of a sweep of SCENE.toml's keys in one runner process, "
        "time each (a warm-up, then the median of the repeats), score it against the scene's "
        "reference, and write DIR/manifest.json, results.csv, report.md, report.html, "
        "pareto.png, contact.png (and a flipbook atlas for sweeps over volume.time). The "
        "parameters come from --param, else the scene's [sweep] table. A rerun reuses the "
        "points already rendered.",
    )
    sweep.add_argument("scene", type=Path, metavar="SCENE.toml")
    _add_out(sweep)
    sweep.add_argument(
        "--param",
        dest="params",
        action="append",
        default=[],
        metavar="KEY=VALUES",
        help="a swept key: KEY=V1,V2,... (TOML values) or KEY=START:STOP:COUNT (repeatable; "
        "replaces the scene's [sweep] params)",
    )
    sweep.add_argument(
        "--zip", action="store_true", help="pair the parameters' values instead of the grid"
    )
    sweep.add_argument(
        "--repeat", type=int, metavar="N", help="timed renders per point (default: [sweep], 3)"
    )
    sweep.add_argument(
        "--budget",
        metavar="METRIC=VALUE",
        help="the error budget of the recommendation: flip=V, rmse=V or max_abs=V "
        "(default: [sweep], flip=0.01)",
    )
    _add_overrides(sweep, " of every point")
    _add_device_options(sweep)

    stability = commands.add_parser(
        "stability",
        help="run the hard-case suites of the shaders on the device and report them",
        description="Run the slab-test, integrator and noise suites on the Vulkan device through "
        "the runner's probe mode, each case against an fp64 reference and its bound, and write "
        "DIR/stability.md. Exits 1 when a case fails.",
    )
    _add_out(stability)
    stability.add_argument(
        "--random-rays",
        type=int,
        default=1_000_000,
        metavar="N",
        help="random rays aimed at box edges and corners (default 1,000,000)",
    )
    stability.add_argument("--no-validation", action="store_true", help="skip validation layers")
    return parser


def _add_out(command: argparse.ArgumentParser) -> None:
    command.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")


def _add_overrides(command: argparse.ArgumentParser, of: str = "") -> None:
    command.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"override a scene value{of}, e.g. --set render.steps=64 (VALUE is TOML; repeatable)",
    )


def _add_device_options(command: argparse.ArgumentParser) -> None:
    command.add_argument(
        "--validation", action="store_true", help="enable the Vulkan validation layers"
    )
    command.add_argument("--device", metavar="SEL", help="which Vulkan device the runner uses")


def _error(message: str, stream: TextIO) -> None:
    for line in message.splitlines() or [""]:
        print(f"vkvol: error: {line}", file=stream)


def _report(manifest: dict[str, Any], manifest_path: Path, out_dir: Path, stream: TextIO) -> None:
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


_PIPELINE_ERRORS = (SceneError, BakeError, RunnerNotFoundError, RunnerError)


def _failure(error: Exception, scene: Path, after: str = "") -> int:
    """Report one of _PIPELINE_ERRORS as every command does; return its exit status. `after`
    is added to a runner failure's message."""
    if isinstance(error, SceneError):
        _error(str(error), sys.stderr)
        return EXIT_SCENE
    if isinstance(error, BakeError):
        _error(f"{scene}: {error}", sys.stderr)
        return EXIT_SCENE
    if isinstance(error, RunnerError):
        if error.stderr:
            sys.stderr.write(error.stderr if error.stderr.endswith("\n") else error.stderr + "\n")
        _error(f"{error}{after}", sys.stderr)
        return error.exit_code
    _error(str(error), sys.stderr)  # RunnerNotFoundError
    return EXIT_ENVIRONMENT


def _render(args: argparse.Namespace) -> int:
    result = _render_scene(args.scene, args.out, args.overrides, args.validation, args.device)
    if isinstance(result, int):
        return result
    _report(result.manifest, result.manifest_path, args.out, sys.stdout)
    return 0


def _render_scene(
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
    except _PIPELINE_ERRORS as error:
        return _failure(error, scene_path)
    except OSError as error:
        _error(f"cannot bake the assets into {out / ASSETS_DIR}: {error}", sys.stderr)
        return EXIT_ENVIRONMENT
    try:
        job_path = write_job(job, out)
    except OSError as error:
        _error(f"cannot write the job to {out}: {error}", sys.stderr)
        return EXIT_ENVIRONMENT
    try:
        result = run_render(job_path, out, validation=validation, device=device)
    except _PIPELINE_ERRORS as error:
        return _failure(error, scene_path)
    if result.stderr:  # warnings of a successful run are still worth seeing
        sys.stderr.write(result.stderr if result.stderr.endswith("\n") else result.stderr + "\n")
    return result


def _bake(args: argparse.Namespace) -> int:
    if args.noise_cells is not None and not args.noise:
        _error("--noise-cells is only for --noise", sys.stderr)
        return EXIT_SCENE
    try:
        scene = load_scene(args.scene, args.overrides)
    except SceneError as error:
        _error(str(error), sys.stderr)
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
    except BakeError as error:
        _error(f"{args.scene}: {error}", sys.stderr)
        return EXIT_SCENE
    except VolumeFileError as error:
        volume_file = json.dumps(str(getattr(scene.volume, "file", "")))
        _error(f"{args.scene}: volume.file = {volume_file}: {error}", sys.stderr)
        return EXIT_SCENE
    except RunnerNotFoundError as error:
        _error(f"{args.scene}: volume.file: reading it needs the runner: {error}", sys.stderr)
        return EXIT_ENVIRONMENT
    except OSError as error:
        _error(f"cannot bake into {args.out}: {error}", sys.stderr)
        return EXIT_ENVIRONMENT
    if not result.assets:
        print(f"vkvol: {args.scene} has no assets to bake (a {scene.volume.kind} volume)")
    state = "written" if result.manifest_written else "unchanged"
    print(f"  bake.json: {result.manifest_path} ({state})", file=sys.stdout)
    return 0


def _gallery(args: argparse.Namespace) -> int:
    scenes = list(args.scenes) or default_scenes()
    if not scenes:
        _error("no scenes to render", sys.stderr)
        return EXIT_SCENE
    names: dict[str, Path] = {}
    for path in scenes:
        if path.stem in names:
            _error(f"{path} and {names[path.stem]} would both be {path.stem}.png", sys.stderr)
            return EXIT_SCENE
        names[path.stem] = path
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        _error(f"cannot write the gallery to {args.out}: {error}", sys.stderr)
        return EXIT_ENVIRONMENT
    entries: list[GalleryEntry] = []
    device: str | None = None
    failure = 0
    with tempfile.TemporaryDirectory(prefix="vkvol-gallery-") as work:
        for path in scenes:
            out = Path(work) / path.stem
            result = _render_scene(path, out, [], args.validation, args.device)
            if isinstance(result, int):
                failure = failure or result
                continue
            (image,) = images_in(result.manifest)
            png = Path(image["png"])
            png = png if png.is_absolute() else out / png
            target = args.out / f"{path.stem}.png"
            try:
                temporary = args.out / f".{target.name}.{os.getpid()}.tmp"
                shutil.copyfile(png, temporary)
                os.replace(temporary, target)
            except OSError as error:
                _error(f"cannot write {target}: {error}", sys.stderr)
                return EXIT_ENVIRONMENT
            gpu_ms = image.get("gpu_ms")
            params = image.get("params")
            render = params.get("render") if isinstance(params, dict) else None
            technique = render.get("technique") if isinstance(render, dict) else None
            entry = GalleryEntry(
                name=path.stem,
                technique=technique if isinstance(technique, str) else "compute",
                width=int(image["width"]),
                height=int(image["height"]),
                gpu_ms=float(gpu_ms) if isinstance(gpu_ms, int | float) else None,
            )
            entries.append(entry)
            info = result.manifest.get("device", {})
            if isinstance(info, dict) and isinstance(info.get("name"), str):
                device = info["name"]
            timing = f"{entry.gpu_ms:.1f} ms GPU" if entry.gpu_ms is not None else "no GPU time"
            print(f"vkvol: {target} ({entry.width}x{entry.height}, {timing})", file=sys.stdout)
    if failure:
        _error(
            f"{len(scenes) - len(entries)} of {len(scenes)} scenes failed; "
            f"{args.out / INDEX_NAME} is not written",
            sys.stderr,
        )
        return failure
    index = args.out / INDEX_NAME
    try:
        index.write_text(index_page(entries, device, args.validation), encoding="utf-8")
    except OSError as error:
        _error(f"cannot write {index}: {error}", sys.stderr)
        return EXIT_ENVIRONMENT
    print(f"  index: {index}", file=sys.stdout)
    return 0


def _reference(args: argparse.Namespace) -> int:
    try:
        scene = load_scene(args.scene, args.overrides)
        path = args.out / f"{args.scene.stem}.exr"
        how = write_reference(scene, path)
    except SceneError as error:
        _error(str(error), sys.stderr)
        return EXIT_SCENE
    except NoClosedFormError as error:
        _error(f"{args.scene}: {error}", sys.stderr)
        return EXIT_SCENE
    print(f"vkvol: reference {path} ({how})")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    try:
        config = config_from(
            args.scene,
            args.out,
            params=args.params,
            zip_values=args.zip,
            repeat=args.repeat,
            budget=args.budget,
            overrides=args.overrides,
            validation=args.validation,
            device=args.device,
        )
        outcome = run_sweep(config)
    except _PIPELINE_ERRORS as error:
        kept = Path(args.out) / "points"
        after = f"; the points rendered before it are kept in {args.out}"
        return _failure(error, args.scene, after if kept.is_dir() else "")
    except SweepInterrupted as error:
        _error(str(error), sys.stderr)
        return error.exit_code
    except OSError as error:
        _error(f"cannot write the sweep into {args.out}: {error}", sys.stderr)
        return EXIT_ENVIRONMENT
    print(
        f"vkvol: {outcome.rendered} point(s) rendered, {outcome.reused} reused from an earlier run"
    )
    print(f"vkvol: {outcome.recommendation}")
    print(f"  report:   {outcome.files['report_html']}")
    print(f"            {outcome.files['report_md']}")
    print(f"  plot:     {outcome.files['pareto_png']}")
    print(f"  manifest: {outcome.manifest_path}")
    return 0


def _stability(args: argparse.Namespace) -> int:
    try:
        runner = find_runner()
    except RunnerNotFoundError as error:
        _error(str(error), sys.stderr)
        return 1
    try:
        rows = run_suites(runner, args.random_rays, validation=not args.no_validation)
    except ProbeError as error:
        _error(str(error), sys.stderr)
        return 1
    devices = subprocess.run(
        [str(runner), "devices", "--json"], capture_output=True, text=True, check=False
    )
    try:
        names = [d["name"] for d in json.loads(devices.stdout)]
        device = next((n for n in names if "llvmpipe" in n), names[0])
    except (ValueError, LookupError, TypeError):
        device = "unknown device"
    args.out.mkdir(parents=True, exist_ok=True)
    report = args.out / "stability.md"
    report.write_text(report_markdown(rows, device))
    failed = [r for r in rows if not r.passed]
    for r in failed:
        _error(f"{r.suite}: {r.case}: {r.measured} (bound {r.bound})", sys.stderr)
    print(f"vkvol: {len(rows) - len(failed)} of {len(rows)} stability cases pass; {report}")
    return 1 if failed else 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_request:  # --help, --version, usage errors
        code = exit_request.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    with _exit_on_sigterm():
        if args.command == "render":
            return _render(args)
        if args.command == "bake":
            return _bake(args)
        if args.command == "gallery":
            return _gallery(args)
        if args.command == "stability":
            return _stability(args)
        if args.command == "reference":
            return _reference(args)
        if args.command == "sweep":
            return _sweep(args)
    parser.error(f"unknown command {args.command}")  # pragma: no cover - argparse checks
    return 2  # pragma: no cover


@contextlib.contextmanager
def _exit_on_sigterm() -> Iterator[None]:
    """Turn SIGTERM into SystemExit, so that `finally` blocks stop the runner we started."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(signum: int, frame: FrameType | None) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
