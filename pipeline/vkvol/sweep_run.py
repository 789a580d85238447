"""`vkvol sweep` (issue #5): render every point of a parameter sweep in one runner process, time
it (a warm-up, the median of the repeats), score it against the scene's reference, and write the
report of speed against error.

The output folder holds:
- `points/NAME.exr`, `.png` and `.json`: one image per point and its record (timings, errors),
  written as each image arrives, so an interrupted sweep keeps what it rendered;
- `references/KEY.exr` and `.json`: the reference images, cached by what they depend on;
- `assets/`: baked assets shared by the points;
- `manifest.json`, `results.csv`, `report.md`, `report.html`, `pareto.png`, `contact.png` and
  for sweeps over `volume.time` a flipbook atlas (`vkvol.sweep_report`).

A point's content hash covers everything its image depends on: the image's job (camera, volume,
render keys, defines), the bytes of the shaders and of every file it reads, the runner's version,
the device selector, and the repeats. A rerun reuses every point whose hash has a complete
record, and renders only the others.
"""

from __future__ import annotations

import contextlib
import copy
import fcntl
import hashlib
import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .files import read_rgba as _read_exr
from .files import write_json as _write_json
from .files import write_rgba as _write_exr
from .job import ASSETS_DIR, build_job, write_job
from .metrics import compare
from .paths import repo_root
from .reference import INTEGRATED_KINDS, NoClosedFormError, procedural_reference, reference_image
from .runner import chosen_device, find_runner, run_render
from .scene import Scene, SceneError, Sweep, load_scene, parse_scene
from .sweep import Param, SweepPoint, cheapest_within, expand, pareto_front, parse_param
from .sweep_report import PointResult, SweepSummary, recommendation_text, write_report

__all__ = ["SweepConfig", "SweepInterrupted", "SweepOutcome", "config_from", "run_sweep"]

RECORD_VERSION = 1
POINTS_DIR = "points"
REFERENCES_DIR = "references"

# The tables of a job whose entries images name, and the image keys that name them.
_SHARED_TABLES: dict[str, tuple[str, ...]] = {
    "luts": ("lut",),
    "textures": ("texture", "noise_texture", "skip_grid", "gradients"),
    "pictures": ("profile",),
}

# Features of a module, as a plot series names them (vkvol.job.shader_defines).
_SERIES_FEATURES: dict[str, str] = {
    "VKVOL_STEP_BY_LENGTH": "length-steps",
    "VKVOL_FEATURE_JITTER": "jitter",
    "VKVOL_FEATURE_EARLY_EXIT": "early-exit",
    "VKVOL_FEATURE_EMPTY_SPACE_SKIP": "skipping",
    "VKVOL_FEATURE_LIGHTING": "lit",
    "VKVOL_FEATURE_SHADOWS": "shadows",
    "VKVOL_FEATURE_GRADIENTS": "gradients",
    "VKVOL_COMPOSITING_CLASSIC": "classic",
    "VKVOL_CLASSIC_FP16": "fp16",
}


class SweepInterrupted(Exception):
    """Ctrl-C (or SIGTERM) stopped the sweep; what was rendered is kept."""

    def __init__(self, message: str, exit_code: int = 130) -> None:
        super().__init__(message)
        self.exit_code = exit_code  # 130 for SIGINT, 128 + N for a signal SystemExit reports


@dataclass
class SweepConfig:
    scene_path: Path
    out: Path
    params: list[Param]
    zip: bool
    repeat: int
    warm_up: bool
    budget_metric: str
    budget: float
    reference: str
    reference_steps: int
    reference_tolerance: float
    reference_shadow_steps: int = 64
    overrides: list[str] = field(default_factory=list)
    validation: bool = False
    device: str | None = None
    # Where references are cached; default DIR/references. Sweeps of one scene may share one.
    references_dir: Path | None = None

    @property
    def references(self) -> Path:
        return self.out / REFERENCES_DIR if self.references_dir is None else self.references_dir


def config_from(
    scene_path: Path,
    out: Path,
    *,
    params: Sequence[str] = (),
    zip_values: bool = False,
    repeat: int | None = None,
    budget: str | None = None,
    overrides: Sequence[str] = (),
    validation: bool = False,
    device: str | None = None,
) -> SweepConfig:
    """The sweep's settings: the command line's, else the scene's `[sweep]` table's, else the
    defaults. Raises SceneError naming what is wrong."""
    scene = load_scene(scene_path, overrides)
    table = scene.sweep if scene.sweep is not None else Sweep()
    if params:
        parsed = [parse_param(text) for text in params]
    else:
        parsed = []
        for key, spec in table.params.items():
            if isinstance(spec, str):
                parsed.append(parse_param(f"{key}={spec}"))
            elif not spec:
                raise SceneError([f"{scene_path}: sweep.params.{key}: needs at least one value"])
            else:
                parsed.append(Param(key, tuple(spec)))
    if repeat is not None and not 1 <= repeat <= 100:
        raise SceneError([f"--repeat {repeat}: must be 1 to 100"])
    ((metric, bound),) = table.budget.items()
    if budget is not None:
        metric, bound = _parse_budget(budget)
    return SweepConfig(
        scene_path=scene_path,
        out=out,
        params=parsed,
        zip=zip_values or table.zip,
        repeat=table.repeat if repeat is None else repeat,
        warm_up=table.warm_up,
        budget_metric=metric,
        budget=bound,
        reference=table.reference,
        reference_steps=table.reference_steps,
        reference_tolerance=table.reference_tolerance,
        reference_shadow_steps=table.reference_shadow_steps,
        overrides=list(overrides),
        validation=validation,
        device=device,
    )


def _parse_budget(text: str) -> tuple[str, float]:
    metric, sep, value = text.partition("=")
    metric = metric.strip()
    if not sep or metric not in ("flip", "rmse", "max_abs"):
        raise SceneError([f"--budget {text}: expected flip=V, rmse=V or max_abs=V"])
    try:
        bound = float(value)
    except ValueError:
        bound = float("nan")
    if not bound > 0 or bound == float("inf"):
        raise SceneError([f"--budget {text}: the bound must be a positive number"])
    return metric, bound


# ---------------------------------------------------------------------------------------------
# Content hashes


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _canonical(value: Any) -> bytes:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


class _Digests:
    """sha256 of files, each read once per sweep."""

    def __init__(self) -> None:
        self._files: dict[str, str] = {}

    def file(self, path: str | Path) -> str:
        key = str(Path(path).absolute())
        if key not in self._files:
            digest = hashlib.sha256()
            try:
                with open(key, "rb") as stream:
                    for block in iter(lambda: stream.read(1 << 20), b""):
                        digest.update(block)
                self._files[key] = digest.hexdigest()
            except OSError:
                self._files[key] = "missing"  # the runner names the missing file
        return self._files[key]

    def tree(self, folder: Path, suffix: str | None = None) -> str:
        files = sorted(p for p in folder.rglob("*") if p.is_file() and suffix in (None, p.suffix))
        return _sha256(_canonical([[str(p.relative_to(folder)), self.file(p)] for p in files]))


def _files_of(job: dict[str, Any]) -> list[str]:
    """Every file the job's first image reads, besides the shaders folder."""
    image = job["images"][0]
    files = [t["path"] for t in job.get("textures", {}).values()]
    files += list(job.get("pictures", {}).values())
    files += list(image["shader"].get("include_map", {}).values())
    files += [image[k] for k in ("depth_image", "background_image") if k in image]
    return sorted(files)


_SHADER_SUFFIXES = (".glsl", ".h", ".inc", ".vert", ".frag", ".comp")


def _file_digests(job: dict[str, Any], digests: _Digests, derived: Path | None = None) -> list[str]:
    """The digests of every file the image reads, and of every shader-like file in the folder
    of a user volume function (its own `#include`s resolve there). Files under `derived`
    (baked assets, made from what the scene says) are left out."""
    files = _files_of(job)
    if derived is not None:
        files = [f for f in files if not Path(f).absolute().is_relative_to(derived.absolute())]
    found = [digests.file(path) for path in files]
    for source in job["images"][0]["shader"].get("include_map", {}).values():
        folder = Path(source).parent
        found += [
            digests.file(path)
            for path in sorted(folder.rglob("*"))
            if path.suffix in _SHADER_SUFFIXES and path.is_file()
        ]
    return found


def _portable(value: Any, out: Path) -> Any:
    """`value` with the checkout's and the output folder's absolute paths made relative, so
    that moving either keeps the keys (the files' contents are hashed apart)."""
    text = json.dumps(value, sort_keys=True)
    for folder, mark in ((out.absolute(), "<out>"), (repo_root(), "<repo>")):
        text = text.replace(json.dumps(str(folder))[1:-1], mark)
    return json.loads(text)


# ---------------------------------------------------------------------------------------------
# One job for the whole sweep


def _series(image: dict[str, Any]) -> str:
    defines = image["shader"].get("defines", {})
    features = [name for define, name in _SERIES_FEATURES.items() if define in defines]
    return "+".join([image.get("technique", "compute"), *features])


def merge_jobs(jobs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One job of every job's images. Their ramps, textures and pictures are renamed by content,
    so points that share one upload it once and points that differ cannot collide."""
    merged: dict[str, Any] = {"version": jobs[0]["version"] if jobs else 1, "images": []}
    for job in jobs:
        for image in job["images"]:
            image = copy.deepcopy(image)
            for table, keys in _SHARED_TABLES.items():
                entries = job.get(table, {})
                for key in keys:
                    name = image["volume"].get(key)
                    if name is None:
                        continue
                    entry = entries[name]
                    renamed = f"{table[:-1]}-{_sha256(_canonical(entry))[:16]}"
                    merged.setdefault(table, {})[renamed] = entry
                    image["volume"][key] = renamed
            merged["images"].append(image)
    return merged


@dataclass
class _Planned:
    point: SweepPoint
    key: str
    name: str
    job: dict[str, Any]  # the point's own job (one image, named `name`)


def _plan(
    points: Sequence[SweepPoint],
    config: SweepConfig,
    runner: Path,
    digests: _Digests,
    device: str,
) -> list[_Planned]:
    shaders = digests.tree(repo_root() / "shaders")
    version = digests.file(runner)  # the binary: a rebuilt runner may render or time otherwise
    planned = []
    for point in points:
        job = build_job(
            point.scene,
            "point",
            origin=str(config.scene_path),
            runner=runner,
            assets_dir=config.out / ASSETS_DIR,
        )
        image = job["images"][0]
        content = {
            "image": _portable(
                {k: v for k, v in image.items() if k not in ("name", "params")}, config.out
            ),
            "tables": _portable({t: job.get(t, {}) for t in _SHARED_TABLES}, config.out),
            "files": _file_digests(job, digests),
            "shaders": shaders,
            "runner": version,
            "device": device,
            "repeat": config.repeat,
            "warm_up": config.warm_up,
        }
        key = _sha256(_canonical(content))
        name = f"p{point.index:04d}-{key[:8]}"
        image["name"] = name
        image["params"] = {
            "sweep": {"point": point.index, "values": point.values},
            **image["params"],
        }
        planned.append(_Planned(point, key, name, job))
    return planned


# ---------------------------------------------------------------------------------------------
# Records: one JSON file per rendered point


def _load_records(points_dir: Path) -> dict[str, dict[str, Any]]:
    """Complete records by key: a record whose EXR and PNG are there."""
    records: dict[str, dict[str, Any]] = {}
    for path in sorted(points_dir.glob("*.json")) if points_dir.is_dir() else []:
        if path.name == "manifest.json" or path.name.startswith("."):
            continue
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(record, dict) or record.get("version") != RECORD_VERSION:
            continue
        out = points_dir.parent
        if all(
            isinstance(record.get(k), str) and (out / record[k]).is_file() for k in ("exr", "png")
        ):
            records[record["key"]] = record
    return records


def _remove_leftovers(out: Path) -> None:
    """What a killed sweep into `out` left half-way: temporary files of the runner or of a
    record write, and the work folders of converged references (a finished one is removed by
    its own run)."""
    points_dir = out / POINTS_DIR
    if points_dir.is_dir():
        for path in points_dir.glob(".*"):
            if ".tmp" in path.name:
                path.unlink(missing_ok=True)
    for work in out.glob(".references-*"):
        if work.is_dir():
            shutil.rmtree(work, ignore_errors=True)


# ---------------------------------------------------------------------------------------------
# References


_QUALITY_KEYS = (
    "technique",
    "steps",
    "step_mode",
    "step_length",
    "jitter",
    "seed",
    "early_exit",
    "compositing",
    "opacity_correction",
    "fp16",
    "reference_step",
)


def reference_scene(
    scene: Scene, steps: int, origin: str, shadow_steps: int | None = None
) -> Scene:
    """The scene as its reference renders it: the compute marcher at `steps` equal steps, with
    none of the approximations a point may sweep (jitter, early exit, length steps, the classic
    loop, empty-space skipping) and, given `shadow_steps`, shadow rays of that many steps.
    Everything the image depends on otherwise stays."""
    raw = scene.model_dump(mode="json", exclude_none=True, exclude={"sweep"})
    render = raw.setdefault("render", {})
    for key in _QUALITY_KEYS:
        render.pop(key, None)
    render["steps"] = steps
    raw["volume"].pop("empty_space_skipping", None)
    if shadow_steps is not None and "lighting" in raw:
        raw["lighting"]["shadow_steps"] = shadow_steps
    return parse_scene(raw, origin)


def _reference_method(scene: Scene, declared: str) -> str:
    plain = scene.lighting is None and scene.geometry is None
    if declared != "auto":
        if declared == "closed-form" and (scene.volume.kind not in ("homogeneous-box", "analytic")):
            raise SceneError(
                [
                    f'sweep.reference = "closed-form": volume.kind = {scene.volume.kind!r} has '
                    "none (closed forms exist for homogeneous-box and analytic)"
                ]
            )
        if declared != "converged" and not plain:
            raise SceneError(
                [
                    f'sweep.reference = "{declared}": it models neither [lighting] nor [geometry]; '
                    'use "converged"'
                ]
            )
        if declared == "fp64" and scene.volume.kind not in INTEGRATED_KINDS:
            raise SceneError(
                [
                    f'sweep.reference = "fp64": volume.kind = {scene.volume.kind!r} is not '
                    f"ported to the fp64 integrator ({', '.join(INTEGRATED_KINDS)} are)"
                ]
            )
        return declared
    if not plain:
        return "converged"
    if scene.volume.kind in ("homogeneous-box", "analytic"):
        return "closed-form"
    if scene.volume.kind in INTEGRATED_KINDS:
        return "fp64"
    return "converged"


@dataclass
class _Reference:
    key: str
    image: npt.NDArray[np.float32]
    how: str
    exr: str  # relative to the output folder


def _references(
    planned: Sequence[_Planned],
    config: SweepConfig,
    runner: Path,
    digests: _Digests,
    device: str,
    say: Callable[[str], None],
) -> dict[str, _Reference]:
    """The reference of each point (by point key), made once per distinct reference scene and
    cached in DIR/references."""
    origin = str(config.scene_path)
    folder = config.references
    wanted: dict[str, tuple[str, Scene]] = {}  # reference key -> (method, scene)
    of_point: dict[str, str] = {}
    # Shadow rays converge too: when any point has them, every reference has many.
    shadowed = any(
        p.point.scene.lighting is not None and p.point.scene.lighting.shadow_steps > 0
        for p in planned
    )
    shadow_steps = config.reference_shadow_steps if shadowed else None
    code = digests.tree(Path(__file__).parent, ".py")  # integrators, closed forms, metrics
    for item in planned:
        method = _reference_method(item.point.scene, config.reference)
        steps = config.reference_steps
        scene = reference_scene(item.point.scene, steps, origin, shadow_steps)
        dump = scene.model_dump(mode="json", exclude_none=True, exclude={"sweep"})
        if method != "converged":
            del dump["render"]["steps"]  # the closed form and the integrator pick their own
        content = {
            "method": method,
            "scene": _portable(dump, config.out),
            # The point's files, less its baked assets (a skip grid is the point's, not the
            # reference's; the flame's profile and noise follow from the scene).
            "files": _file_digests(item.job, digests, derived=config.out / ASSETS_DIR),
            "tolerance": config.reference_tolerance,
            "code": code,
        }
        if method == "converged":
            content["shaders"] = digests.tree(repo_root() / "shaders")
            content["runner"] = digests.file(runner)
            content["device"] = device
        key = _sha256(_canonical(content))[:16]
        wanted[key] = (method, scene)
        of_point[item.key] = key

    made: dict[str, _Reference] = {}
    to_render: dict[str, Scene] = {}
    for key, (method, scene) in wanted.items():
        exr, meta = folder / f"{key}.exr", folder / f"{key}.json"
        if exr.is_file() and meta.is_file():
            with contextlib.suppress(OSError, ValueError, KeyError):
                how = json.loads(meta.read_text(encoding="utf-8"))["how"]
                made[key] = _Reference(key, _read_exr(exr), how, os.path.relpath(exr, config.out))
                continue
        if method == "converged":
            to_render[key] = scene
            continue
        say(f"vkvol: reference {key} ({method}) ...")
        if method == "closed-form":
            image = reference_image(scene)
            how = "closed form, fp64"
        else:
            try:
                converged = procedural_reference(
                    scene, config.reference_tolerance, assets_dir=config.out / ASSETS_DIR
                )
            except NoClosedFormError as error:
                raise SceneError([f'{origin}: sweep.reference = "fp64": {error}']) from None
            image = converged.image.astype(np.float32)
            state = "within" if converged.change <= config.reference_tolerance else "NOT within"
            how = (
                f"fp64 CPU integration, {converged.steps} steps; the last doubling changed "
                f"{converged.change:.2e}, {state} the tolerance {config.reference_tolerance:g}"
            )
        _write_exr(exr, image)
        _write_json(meta, {"how": how, "method": method})
        made[key] = _Reference(key, image, how, os.path.relpath(exr, config.out))
    if to_render:
        made.update(_converged(to_render, config, runner, say))
    return {point: made[key] for point, key in of_point.items()}


def _converged(
    scenes: dict[str, Scene], config: SweepConfig, runner: Path, say: Callable[[str], None]
) -> dict[str, _Reference]:
    """Converged renders: each reference scene at N and 2N steps in one runner process; the
    2N image is the reference, and how much it changed says how converged it is."""
    folder = config.references
    origin = str(config.scene_path)
    jobs = []
    steps = config.reference_steps
    for key, scene in scenes.items():
        shadows = scene.lighting.shadow_steps if scene.lighting is not None else None
        for label, count in (("a", steps), ("b", 2 * steps)):
            twin = reference_scene(scene, count, origin, shadows)
            jobs.append(
                build_job(
                    twin,
                    f"{key}-{label}",
                    origin=origin,
                    runner=runner,
                    assets_dir=config.out / ASSETS_DIR,
                )
            )
    say(f"vkvol: rendering {len(scenes)} converged reference(s) at {steps} and {2 * steps} steps")
    with tempfile.TemporaryDirectory(dir=config.out, prefix=".references-") as work:
        job_path = write_job(merge_jobs(jobs), Path(work))
        run_render(job_path, Path(work), validation=config.validation, device=config.device)
        made = {}
        for key in scenes:
            coarse = _read_exr(Path(work) / f"{key}-a.exr")
            fine = _read_exr(Path(work) / f"{key}-b.exr")
            change = float(np.max(np.abs(fine - coarse)))
            state = "within" if change <= config.reference_tolerance else "NOT within"
            how = (
                f"converged compute render, {2 * steps} steps; {steps} steps differ by "
                f"{change:.2e}, {state} the tolerance {config.reference_tolerance:g}"
            )
            exr = folder / f"{key}.exr"
            _write_exr(exr, fine)
            _write_json(folder / f"{key}.json", {"how": how, "method": "converged"})
            made[key] = _Reference(key, fine, how, os.path.relpath(exr, config.out))
    return made


# ---------------------------------------------------------------------------------------------
# The sweep


@dataclass
class SweepOutcome:
    summary: SweepSummary | None  # None when interrupted
    manifest_path: Path
    files: dict[str, Any]
    rendered: int  # points rendered by this run
    reused: int  # points an earlier run had rendered
    recommendation: str = ""


# The record's keys that a PointResult carries as they are.
_RECORD_FIELDS = (
    "series",
    "technique",
    "gpu_ms",
    "gpu_ms_runs",
    "cpu_ms",
    "samples",
    "samples_per_second",
    "exr",
    "png",
    "shader_hash",
)


def _record_from_event(
    event: dict[str, Any], item: _Planned, device: dict[str, str]
) -> dict[str, Any]:
    image = item.job["images"][0]
    return {
        "version": RECORD_VERSION,
        "key": item.key,
        "name": item.name,
        "index": item.point.index,
        "values": item.point.values,
        "technique": image.get("technique", "compute"),
        "series": _series(image),
        "gpu_ms": float(event["gpu_ms"]),
        "gpu_ms_runs": [float(v) for v in event.get("gpu_ms_runs", [event["gpu_ms"]])],
        "cpu_ms": float(event.get("cpu_ms", 0.0)),
        "samples": int(event["samples"]),
        "samples_per_second": float(event.get("samples_per_second", 0.0)),
        "shader_hash": str(event.get("shader_hash", "")),
        "exr": f"{POINTS_DIR}/{event['exr']}",
        "png": f"{POINTS_DIR}/{event['png']}",
        "device": device.get("name", ""),
        "driver": device.get("driver", ""),
    }


def _pipelines(
    planned: Sequence[_Planned], records: dict[str, dict[str, Any]], built: list[dict[str, Any]]
) -> list[dict[str, Any]]:
    """One entry per pipeline (shader permutation and technique) the sweep's rendered points
    used, with how many images it served, whether rendered by this run or an earlier one; those
    this run's runner built also carry its `compile_ms`, `cached` and `images_this_run`."""
    this_run = {(p.get("shader"), p.get("technique")): p for p in built}
    entries: dict[tuple[str, str], dict[str, Any]] = {}
    for item in planned:
        record = records.get(item.key)
        if record is None:
            continue
        which = (record.get("shader_hash", ""), record.get("technique", ""))
        entry = entries.setdefault(which, {"shader": which[0], "technique": which[1], "images": 0})
        entry["images"] += 1
    for which, entry in entries.items():
        runner_entry = this_run.get(which, {})
        entry["images_this_run"] = runner_entry.get("images", 0)
        entry.update({k: runner_entry[k] for k in ("compile_ms", "cached") if k in runner_entry})
    return sorted(entries.values(), key=lambda e: (e["technique"], e["shader"]))


def _manifest(
    config: SweepConfig,
    planned: Sequence[_Planned],
    records: dict[str, dict[str, Any]],
    skipped: Sequence[str],
    *,
    complete: bool,
    built: list[dict[str, Any]],
    rendered: int,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    done = [records[p.key] for p in planned if p.key in records]
    return {
        "version": 1,
        "scene": str(config.scene_path),
        "params": {p.key: list(p.values) for p in config.params},
        "zip": config.zip,
        "repeat": config.repeat,
        "warm_up": config.warm_up,
        "budget": {config.budget_metric: config.budget},
        "overrides": config.overrides,
        "complete": complete,
        "points_total": len(planned),
        "points_done": len(done),
        "rendered_this_run": rendered,
        "skipped": list(skipped),
        "pipelines": _pipelines(planned, records, built),
        "points": done,
        **(extra or {}),
    }


class SweepBusy(OSError):
    """Another sweep is writing into the same output folder."""


LOCK_NAME = ".lock"


def run_sweep(config: SweepConfig, say: Callable[[str], None] = print) -> SweepOutcome:
    """Expand, render what is not rendered yet, score, and report. Raises SceneError (bad
    sweep), RunnerError (the runner failed, or --device names no device; the points it rendered
    are kept), SweepInterrupted (Ctrl-C; likewise) and SweepBusy (another sweep holds the output
    folder). A bad sweep or device is refused before the output folder is made."""
    skipped: list[str] = []
    points = expand(config.scene_path, config.params, config.zip, config.overrides, skipped)
    for point in points:  # a reference the scene cannot have is named before anything renders
        _reference_method(point.scene, config.reference)
    runner = find_runner()
    # Keys name the device itself, not the selector: "lavapipe", "llvmpipe", "0" and the
    # default are one device (its index is left out: it moves when a device is added).
    chosen = chosen_device(config.device, runner)
    device = " | ".join(str(chosen.get(k, "")) for k in ("name", "type", "driver_info"))
    for line in skipped:
        say(f"vkvol: skipped {line}")
    config.out.mkdir(parents=True, exist_ok=True)
    # One sweep at a time per folder: the lock goes with the process, however it ends.
    with open(config.out / LOCK_NAME, "a+b") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepBusy(
                f"another vkvol sweep is writing into {config.out} (it holds "
                f"{config.out / LOCK_NAME}); wait for it, or sweep into another folder"
            ) from None
        return _run_sweep_locked(config, say, points, skipped, runner, device)


def _run_sweep_locked(
    config: SweepConfig,
    say: Callable[[str], None],
    points: list[SweepPoint],
    skipped: list[str],
    runner: Path,
    device: str,
) -> SweepOutcome:
    digests = _Digests()
    out = config.out
    points_dir = out / POINTS_DIR
    points_dir.mkdir(parents=True, exist_ok=True)
    _remove_leftovers(out)
    planned = _plan(points, config, runner, digests, device)
    records = _load_records(points_dir)
    todo = [p for p in planned if p.key not in records]
    reused = len(planned) - len(todo)
    say(
        f"vkvol: sweep of {len(planned)} point(s) over {', '.join(p.key for p in config.params)}"
        f"; {reused} already rendered, {len(todo)} to render"
    )
    manifest_path = out / "manifest.json"
    pipelines: list[dict[str, Any]] = []
    rendered = 0

    def partial() -> dict[str, Any]:
        return _manifest(
            config, planned, records, skipped, complete=False, built=pipelines,
            rendered=rendered,
        )  # fmt: skip

    try:
        if todo:
            by_name = {p.name: p for p in todo}
            device: dict[str, str] = {}

            def record(event: dict[str, Any]) -> None:
                nonlocal rendered
                if event.get("event") == "start":
                    device.update(
                        name=str(event.get("device", "")), driver=str(event.get("driver", ""))
                    )
                elif event.get("event") == "image" and event.get("name") in by_name:
                    item = by_name[event["name"]]
                    entry = _record_from_event(event, item, device)
                    _write_json(points_dir / f"{item.name}.json", entry)
                    records[item.key] = entry
                    rendered += 1

            job_path = write_job(merge_jobs([p.job for p in todo]), out)
            result = run_render(
                job_path,
                points_dir,
                validation=config.validation,
                device=config.device,
                repeat=config.repeat,
                warm_up=config.warm_up,
                on_event=record,
            )
            pipelines = list(result.manifest.get("pipelines", []))

        # Scoring comes after the renders: on lavapipe it would compete with them for the CPU.
        references = _references(planned, config, runner, digests, device, say)
        rendered_now = {p.key for p in todo}
        results: list[PointResult] = []
        for item in planned:
            entry = records[item.key]
            reference = references[item.key]
            errors = entry.get("errors")
            if not isinstance(errors, dict) or errors.get("reference") != reference.key:
                measured = compare(reference.image, _read_exr(out / entry["exr"]), "hdr")
                # JSON has no infinity: an image equal to its reference has PSNR null.
                errors = {
                    "reference": reference.key,
                    **{
                        k: None if isinstance(v, float) and not math.isfinite(v) else v
                        for k, v in measured.as_dict().items()
                    },
                }
                entry["errors"] = errors
                _write_json(points_dir / f"{item.name}.json", entry)
            results.append(
                PointResult(
                    index=item.point.index,
                    name=item.name,
                    values=item.point.values,
                    key=item.key,
                    resumed=item.key not in rendered_now,
                    **{k: entry[k] for k in _RECORD_FIELDS},
                    **{k: errors[k] for k in ("rmse", "max_abs", "flip")},
                )
            )
        rows = [{"gpu_ms": r.gpu_ms, "error": getattr(r, config.budget_metric)} for r in results]
        front = pareto_front(rows, time="gpu_ms", error="error")
        best = cheapest_within(rows, config.budget, time="gpu_ms", error="error")
        first = records[planned[0].key]
        methods = sorted({r.how for r in references.values()})
        summary = SweepSummary(
            scene=str(config.scene_path),
            device=first.get("device", ""),
            driver=first.get("driver", ""),
            params=[p.key for p in config.params],
            zip=config.zip,
            repeat=config.repeat,
            budget_metric=config.budget_metric,
            budget=config.budget,
            reference=methods[0]
            if len(methods) == 1
            else f"{len(methods)} references: " + "; ".join(methods),
            reference_exr=next(iter(references.values())).exr if len(references) else None,
            points=results,
            skipped=skipped,
            pareto=front,
            recommended=best,
        )
        files = write_report(out, summary)
        recommendation = recommendation_text(summary)
        devices = sorted({records[p.key].get("device", "") for p in planned})
        extra = {
            "device": summary.device,
            "driver": summary.driver,
            "devices": devices,
            "references": {r.key: {"how": r.how, "exr": r.exr} for r in references.values()},
            "pareto": [results[i].name for i in front],
            "recommended": results[best].name if best is not None else None,
            "recommendation": recommendation,
            "report": {
                k: (str(v) if isinstance(v, Path) else [str(x) for x in v])
                for k, v in files.items()
            },
        }
        if len(devices) > 1:
            say(f"vkvol: warning: the points were rendered on different devices: {devices}")
        manifest = _manifest(
            config,
            planned,
            records,
            skipped,
            complete=True,
            built=pipelines,
            rendered=rendered,
            extra=extra,
        )
        _write_json(manifest_path, manifest)
    except (KeyboardInterrupt, SystemExit) as stop:
        _write_json(manifest_path, partial())
        code = stop.code if isinstance(stop, SystemExit) and isinstance(stop.code, int) else 130
        raise SweepInterrupted(
            f"interrupted: {len(records)} of {len(planned)} points are rendered (in "
            f"{points_dir}); run the same command again to render the rest",
            code,
        ) from stop
    except BaseException:
        # The runner failed, or scoring or the report did: the manifest says what there is.
        _write_json(manifest_path, partial())
        raise
    return SweepOutcome(summary, manifest_path, files, rendered, reused, recommendation)
