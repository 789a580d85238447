"""References of a sweep's points: the closed form, the fp64 integration or a converged render,
one per distinct reference scene, cached in `DIR/references/` by what they depend on."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..cpu.closed_form import NoClosedFormError, closed_form_image, closed_form_refusal
from ..cpu.reference import integrated_reference, not_integrable
from ..files import read_rgba, write_json, write_rgba
from ..job.build import ASSETS_DIR, build_job, write_job
from ..job.stage import Stager
from ..runner import run_render
from ..scene import Scene, SceneError, parse_scene
from .config import SweepConfig
from .keys import canonical, scene_content, sha256, tree_digest
from .merge import merge_jobs
from .plan import Planned

__all__ = ["Reference", "make_references", "reference_method", "reference_scene"]


_QUALITY_KEYS = (
    "technique",
    "steps",
    "step_mode",
    "step_length",
    "optical_step",
    "jitter",
    "seed",
    "early_exit",
    "compositing",
    "opacity_correction",
    "fp16",
    "reference_step",
    "octave_limit",
    "noise_early_out",
)


def reference_scene(
    scene: Scene, steps: int, origin: str, shadow_steps: int | None = None
) -> Scene:
    """The scene as its reference renders it: the compute marcher at `steps` equal steps, with
    none of the approximations a point may sweep (jitter, early exit, length or majorant steps,
    the classic loop, empty-space skipping, the light volume) and, given `shadow_steps`, shadow
    rays of that many steps. Everything the image depends on otherwise stays."""
    raw = scene.model_dump(mode="json", exclude_none=True, exclude={"sweep"})
    render = raw.setdefault("render", {})
    for key in _QUALITY_KEYS:
        render.pop(key, None)
    render["steps"] = steps
    raw["volume"].pop("empty_space_skipping", None)
    if "lighting" in raw:
        raw["lighting"].pop("light_volume", None)  # a shadow ray from every sample
    if shadow_steps is not None and "lighting" in raw:
        raw["lighting"]["shadow_steps"] = shadow_steps
    return parse_scene(raw, origin)


def reference_method(scene: Scene, declared: str) -> str:
    refused = closed_form_refusal(scene)
    if declared == "closed-form" and refused is not None:
        other = '"fp64" or "converged"' if not_integrable(scene) is None else '"converged"'
        raise SceneError([f'sweep.reference = "closed-form": {refused}; use {other}'])
    if declared == "fp64" and (why := not_integrable(scene)) is not None:
        raise SceneError([f'sweep.reference = "fp64": {why}; use "converged"'])
    if declared != "auto":
        return declared
    if refused is None:
        return "closed-form"
    if not_integrable(scene) is None:
        return "fp64"
    return "converged"


@dataclass
class Reference:
    key: str
    image: npt.NDArray[np.float32]
    how: str
    exr: str  # relative to the output folder


def _reference_keys(
    planned: Sequence[Planned],
    config: SweepConfig,
    runner: Path,
    stager: Stager,
    device: str,
) -> tuple[dict[str, tuple[str, Scene]], dict[str, str]]:
    """The reference of each point: {reference key: (method, reference scene)} and {point key:
    reference key}. A key covers the reference scene (its files by content), the method, the
    tolerance and the pipeline's code; a converged one also the shaders, the runner and the
    device."""
    origin = str(config.scene_path)
    wanted: dict[str, tuple[str, Scene]] = {}
    of_point: dict[str, str] = {}
    # Shadow rays converge too: when any point has them, every reference has many.
    shadowed = any(
        p.point.scene.lighting is not None and p.point.scene.lighting.shadowed for p in planned
    )
    shadow_steps = config.reference_shadow_steps if shadowed else None
    code = tree_digest(Path(__file__).resolve().parents[1], ".py", stager)  # the vkvol package
    for item in planned:
        method = reference_method(item.point.scene, config.reference)
        scene = reference_scene(item.point.scene, config.reference_steps, origin, shadow_steps)
        dump = scene.model_dump(exclude_none=True, exclude={"sweep"})
        if method != "converged":
            del dump["render"]["steps"]  # the closed form and the integrator pick their own
        content = {
            "method": method,
            "scene": scene_content(dump, stager),
            "tolerance": config.reference_tolerance,
            "code": code,
        }
        if method == "converged":
            # The point's staged shader tree and user function name their contents.
            shader = item.image.shader
            content["shaders"] = [shader.include_dirs, shader.include_map]
            content["runner"] = stager.digest(runner)
            content["device"] = device
        key = sha256(canonical(content))[:16]
        wanted[key] = (method, scene)
        of_point[item.key] = key
    return wanted, of_point


def _cached(folder: Path, key: str, out: Path) -> Reference | None:
    exr, meta = folder / f"{key}.exr", folder / f"{key}.json"
    if exr.is_file() and meta.is_file():
        with contextlib.suppress(OSError, ValueError, KeyError):
            how = json.loads(meta.read_text(encoding="utf-8"))["how"]
            return Reference(key, read_rgba(exr), how, os.path.relpath(exr, out))
    return None


def _fp64(key: str, method: str, scene: Scene, config: SweepConfig, runner: Path) -> Reference:
    """A closed-form or fp64-integrated reference, written to the cache; a texture's voxels are
    read through `runner` where they need it (OpenVDB, TIFF)."""
    try:
        if method == "closed-form":
            image = closed_form_image(scene, runner=runner)
            how = "closed form, fp64"
        else:
            # Kept after each doubling, so that an interrupted sweep resumes its reference.
            converged = integrated_reference(
                scene,
                config.reference_tolerance,
                assets_dir=config.out / ASSETS_DIR,
                runner=runner,
                checkpoint=config.references / f"{key}.partial.npz",
                fingerprint=key,
            )
            image = converged.image.astype(np.float32)
            state = "within" if converged.change <= config.reference_tolerance else "NOT within"
            how = (
                f"fp64 CPU integration, {converged.steps} steps; the last doubling changed "
                f"{converged.change:.2e}, {state} the tolerance {config.reference_tolerance:g}"
            )
    except NoClosedFormError as error:
        raise SceneError([f'{config.scene_path}: sweep.reference = "{method}": {error}']) from None
    exr = config.references / f"{key}.exr"
    write_rgba(exr, image)
    write_json(config.references / f"{key}.json", {"how": how, "method": method})
    return Reference(key, image, how, os.path.relpath(exr, config.out))


def make_references(
    planned: Sequence[Planned],
    config: SweepConfig,
    runner: Path,
    stager: Stager,
    device: str,
    say: Callable[[str], None],
) -> dict[str, Reference]:
    """The reference of each point (by point key), made once per distinct reference scene and
    cached in DIR/references."""
    wanted, of_point = _reference_keys(planned, config, runner, stager, device)
    made: dict[str, Reference] = {}
    to_render: dict[str, Scene] = {}
    for key, (method, scene) in wanted.items():
        cached = _cached(config.references, key, config.out)
        if cached is not None:
            made[key] = cached
        elif method == "converged":
            to_render[key] = scene
        else:
            say(f"vkvol: reference {key} ({method}) ...")
            made[key] = _fp64(key, method, scene, config, runner)
    if to_render:
        made.update(converged_references(to_render, config, runner, say))
    return {point: made[key] for point, key in of_point.items()}


def converged_references(
    scenes: dict[str, Scene], config: SweepConfig, runner: Path, say: Callable[[str], None]
) -> dict[str, Reference]:
    """Converged renders: each reference scene at N and 2N steps in one runner process; the
    2N image is the reference, and how much it changed says how converged it is."""
    origin = str(config.scene_path)
    steps = config.reference_steps
    say(f"vkvol: rendering {len(scenes)} converged reference(s) at {steps} and {2 * steps} steps")
    with tempfile.TemporaryDirectory(dir=config.out, prefix=".references-") as work:
        stager = Stager(Path(work))
        jobs = []
        for key, scene in scenes.items():
            shadows = scene.lighting.shadow_steps if scene.lighting is not None else None
            for label, count in (("a", steps), ("b", 2 * steps)):
                twin = reference_scene(scene, count, origin, shadows)
                jobs.append(
                    build_job(
                        twin,
                        f"{key}-{label}",
                        stager,
                        origin=origin,
                        runner=runner,
                        assets_dir=config.out / ASSETS_DIR,
                    )
                )
        job_path = write_job(merge_jobs(jobs), Path(work))
        run_render(
            job_path,
            Path(work),
            validation=config.validation,
            device=config.device,
            names=stager.original_names,
            timeout=config.timeout,
        )
        return {key: _converged(Path(work), key, config) for key in scenes}


def _converged(work: Path, key: str, config: SweepConfig) -> Reference:
    steps = config.reference_steps
    coarse = read_rgba(work / f"{key}-a.exr")
    fine = read_rgba(work / f"{key}-b.exr")
    change = float(np.max(np.abs(fine - coarse)))
    state = "within" if change <= config.reference_tolerance else "NOT within"
    how = (
        f"converged compute render, {2 * steps} steps; {steps} steps differ by "
        f"{change:.2e}, {state} the tolerance {config.reference_tolerance:g}"
    )
    exr = config.references / f"{key}.exr"
    write_rgba(exr, fine)
    write_json(config.references / f"{key}.json", {"how": how, "method": "converged"})
    return Reference(key, fine, how, os.path.relpath(exr, config.out))
