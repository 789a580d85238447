"""`vkvol preview SCENE.toml`: a live window on the scene (the runner's vkvol-preview), rebuilt
within a second when the scene file, a GLSL file of the user's or a shader of vkvol's own is
saved. A scene that no longer loads is shown in the window as its error, the last good frame
staying up until the file is fixed."""

from __future__ import annotations

import argparse
import copy
import json
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

import tomli_w
from pydantic import BaseModel

from ..files import write_text
from ..job.build import ASSETS_DIR, build_job, write_job
from ..job.stage import StageError, Stager
from ..paths import default_cache_dir
from ..runner import find_runner
from ..scene import (
    TECHNIQUES,
    Scene,
    SceneError,
    apply_overrides,
    load_scene,
    parse_scene,
    read_scene,
)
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
    preview.epilog = (
        "Commands read on stdin, one JSON object a line, go to the window as they are (see "
        "docs/preview.md): a script can orbit, zoom, press keys and take screenshots."
    )
    preview.set_defaults(run=run)


def stage(scene_path: Path, overrides: Sequence[str], out: Path) -> tuple[Path, list[Path], Stager]:
    """The scene built into `out/job.json`, the files it was made from (to watch), and the
    stager that copied them."""
    scene = load_scene(scene_path, overrides)
    stager = Stager(out)
    job = build_job(
        scene, scene_path.stem, stager, origin=str(scene_path), assets_dir=out / ASSETS_DIR
    )
    return write_job(job, out), [scene_path.absolute(), *stager.originals()], stager


def modified(files: Sequence[Path]) -> dict[Path, float]:
    times = {}
    for path in files:
        try:
            times[path] = path.stat().st_mtime
        except OSError:
            times[path] = -1.0
    return times


def _absolute(raw: Any, model: Any) -> Any:
    """`raw` (a scene's TOML tables) with every file the validated `model` resolved given as
    that absolute path, so that the file can be written anywhere."""
    if isinstance(raw, dict) and isinstance(model, BaseModel):
        return {key: _absolute(value, getattr(model, key, None)) for key, value in raw.items()}
    if isinstance(raw, str) and isinstance(model, Path):
        return str(model)
    if isinstance(raw, list) and isinstance(model, list) and len(raw) == len(model):
        return [_absolute(value, part) for value, part in zip(raw, model, strict=True)]
    return raw


def screenshot_scene(
    scene_path: Path, overrides: Sequence[str], values: dict[str, Any], toml: Path
) -> None:
    """Write `toml`: the scene with its overrides and the preview's values (camera, steps,
    density, time), its files named by absolute paths. It is read back and must be the scene
    the values make, or a SceneError says how it is not."""
    raw = read_scene(scene_path)
    apply_overrides(raw, overrides)
    scene = parse_scene(raw, str(scene_path), (), scene_path.absolute().parent)
    shot = copy.deepcopy(raw)
    shot.setdefault("camera", {}).update(values["camera"])
    shot.setdefault("render", {})["steps"] = values["render"]["steps"]
    volume = shot.setdefault("volume", {})
    volume["density"] = values["volume"]["density"]
    if "time" in type(scene.volume).model_fields:
        volume["time"] = values["volume"]["time"]
    expected = parse_scene(shot, str(scene_path), (), scene_path.absolute().parent)
    text = (
        f"# vkvol preview's screenshot of {scene_path.absolute()}: `vkvol render` of this file\n"
        "# renders the screenshot's image.\n" + tomli_w.dumps(_absolute(shot, expected))
    )
    write_text(toml, text)
    if load_scene(toml) != expected:
        raise SceneError([f"{toml}: does not read back as the previewed scene"])


# The keys that change the scene's shader, reported by the window: the technique cycles, the
# features toggle (scene keys of [render]).
TECHNIQUE_KEY = "t"
FEATURE_KEYS = {
    "j": "render.jitter",
    "o": "render.opacity_correction",
    "h": "render.fp16",
    "n": "render.noise_early_out",
}


def key_override(scene: Scene, key: str) -> str | None:
    """The `--set` a scene key makes of the scene as it is now; None for another key."""
    if key == TECHNIQUE_KEY:
        at = TECHNIQUES.index(scene.render.technique)
        return f'render.technique="{TECHNIQUES[(at + 1) % len(TECHNIQUES)]}"'
    if key in FEATURE_KEYS:
        name = FEATURE_KEYS[key]
        value = getattr(scene.render, name.split(".")[1])
        return f"{name}={'false' if value else 'true'}"
    return None


class Session:
    """One window and what `vkvol preview` keeps for it: the scene's overrides (the user's, then
    the scene keys pressed), the staged files' original names, and the line to the window."""

    def __init__(self, args: argparse.Namespace, out: Path, stager: Stager) -> None:
        self.scene = args.scene
        self.out = out
        self.overrides = list(args.overrides)
        self.original_names = stager.original_names
        self.restage = threading.Event()
        self._sending = threading.Lock()
        self.window: subprocess.Popen[str] | None = None

    def send_line(self, line: str) -> None:
        assert self.window is not None and self.window.stdin is not None
        with self._sending:
            try:
                self.window.stdin.write(line if line.endswith("\n") else line + "\n")
                self.window.stdin.flush()
            except (OSError, ValueError):
                pass  # the window has closed; its exit status follows

    def send(self, **message: Any) -> None:
        self.send_line(json.dumps(message))

    def forward_stdin(self) -> None:
        """Commands on this command's stdin go to the window as they are (scripts, tests)."""
        for line in sys.stdin:
            self.send_line(line)

    def relay(self, out: IO[str]) -> None:
        """Copies the window's events to `out`. The window names the staged copies of files in
        its compile errors: those are shown again with the user's names. A scene key adds its
        override and asks for a restage; a screenshot gets its TOML beside its EXR."""
        assert self.window is not None and self.window.stdout is not None
        for line in self.window.stdout:
            out.write(line)
            out.flush()
            try:
                event = json.loads(line)
            except ValueError:
                continue
            if not isinstance(event, dict):
                continue
            kind = event.get("event")
            if kind == "error" and not event.get("fatal"):
                renamed = self.original_names(str(event.get("message", "")))
                if renamed != event.get("message"):
                    self.send(cmd="error", message=renamed)
            elif kind == "key":
                try:
                    change = key_override(load_scene(self.scene, self.overrides), event["key"])
                except SceneError:
                    continue  # the scene does not load now; the window shows why
                if change is not None:
                    self.overrides.append(change)
                    self.restage.set()
            elif kind == "screenshot":
                self.write_screenshot_scene(event)

    def write_screenshot_scene(self, event: dict[str, Any]) -> None:
        toml = Path(event["exr"]).with_suffix(".toml")
        try:
            screenshot_scene(self.scene, self.overrides, event["values"], toml)
        except (SceneError, OSError) as problem:
            error(f"screenshot {event['exr']}: cannot write its scene {toml}: {problem}")
            return
        print(
            f"vkvol: screenshot {event['exr']} and {event['png']}; "
            f"`vkvol render {toml} --out DIR` renders it again",
            file=sys.stderr,
        )

    def watch(self, watched: list[Path]) -> None:
        """Until the window closes: restage the scene when a file it was made from changes or
        a scene key asks, and reload the window, or show it why the scene does not load."""
        assert self.window is not None
        seen = modified(watched)
        while self.window.poll() is None:
            time.sleep(POLL_S)
            now = modified(watched)
            if now == seen and not self.restage.is_set():
                continue
            self.restage.clear()
            seen = now
            try:
                job_path, watched, stager = stage(self.scene, self.overrides, self.out)
                self.original_names = stager.original_names
                seen = modified(watched)
                self.send(cmd="reload", job=str(job_path))
            except PIPELINE_ERRORS as problem:
                self.send(cmd="error", message=str(problem))
            except (StageError, OSError) as problem:
                self.send(cmd="error", message=f"cannot stage {self.scene}: {problem}")


def run(args: argparse.Namespace) -> int:
    out = args.out or Path(tempfile.mkdtemp(prefix="vkvol-preview-"))
    try:
        job_path, watched, stager = stage(args.scene, args.overrides, out)
    except PIPELINE_ERRORS as problem:
        return failure(problem, args.scene)
    except (StageError, OSError) as problem:
        error(f"cannot stage {args.scene} into {out}: {problem}")
        return EXIT_ENVIRONMENT
    preview = find_runner().parent / "vkvol-preview"
    if not preview.is_file():
        error(
            f"{preview} is not built: the build needs GLFW 3.3 and stb_easy_font.h "
            "(Debian: libglfw3-dev, libstb-dev)"
        )
        return EXIT_ENVIRONMENT
    command = [str(preview), str(job_path)]
    command += ["--validation"] if args.validation else []
    command += ["--device", args.device] if args.device else []
    cache = default_cache_dir()  # the SPIR-V, pipeline and volume caches `vkvol render` uses
    command += ["--cache-dir", str(cache)] if cache is not None else []
    session = Session(args, out, stager)
    session.window = subprocess.Popen(
        command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    relay = threading.Thread(target=session.relay, args=(sys.stdout,), daemon=True)
    relay.start()
    threading.Thread(target=session.forward_stdin, daemon=True).start()
    try:
        session.watch(watched)
    except KeyboardInterrupt:
        session.send(cmd="quit")
    code = session.window.wait()
    relay.join()
    return code
