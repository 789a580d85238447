"""The three techniques over one volume function: the compute marcher, the talk's RayMarchPS on
the box's back faces ("fragment"), and view-aligned slices blended back to front ("slices")."""

from __future__ import annotations

import copy
import json
import subprocess
from pathlib import Path
from typing import Any

import flip_evaluator
import numpy as np
import numpy.typing as npt
import pytest
from support import REPO_ROOT, read_exr

SHADERS = REPO_ROOT / "shaders"
TECHNIQUES = SHADERS / "techniques"
SOURCES: dict[str, Any] = {
    "compute": str(TECHNIQUES / "march.comp.glsl"),
    "fragment": [str(TECHNIQUES / "box_proxy.vert.glsl"), str(TECHNIQUES / "box_proxy.frag.glsl")],
    "slices": [str(TECHNIQUES / "slices.vert.glsl"), str(TECHNIQUES / "slices.frag.glsl")],
}
BOX_MIN = np.array([-1.0, -0.7, -0.8])
BOX_MAX = np.array([1.1, 0.9, 0.6])
DENSITY = 1.3
W, H = 64, 48
FOV_Y_DEG = 50.0


def image(name: str, technique: str, eye: list[float], **changes: Any) -> dict[str, Any]:
    spec: dict[str, Any] = {
        "name": name,
        "technique": technique,
        "shader": {
            "source": SOURCES[technique],
            "include_dirs": [str(SHADERS / "include"), str(SHADERS)],
            "defines": {"VKVOL_VOLUME_KIND": "1"},
        },
        "width": W,
        "height": H,
        "camera": {"eye": eye, "target": [0.05, 0.1, -0.1], "fov_y_deg": FOV_Y_DEG},
        "volume": {
            "bounds_min": BOX_MIN.tolist(),
            "bounds_max": BOX_MAX.tolist(),
            "density": DENSITY,
        },
        "render": {"steps": 64, "mode": "absorption", "background": [1.0, 0.8, 0.6, 1.0]},
    }
    for key, value in changes.items():
        spec[key] = {**spec.get(key, {}), **value} if isinstance(value, dict) else value
    return spec


def render(
    runner: Path, tmp_path: Path, images: list[dict[str, Any]], luts: dict[str, Any] | None = None
) -> tuple[dict[str, npt.NDArray[np.float32]], dict[str, Any]]:
    job: dict[str, Any] = {"version": 2, "images": images}
    if luts:
        job["luts"] = luts
    (tmp_path / "job.json").write_text(json.dumps(job))
    out = tmp_path / "out"
    done = subprocess.run(
        [str(runner), "render", str(tmp_path / "job.json"), "--out", str(out), "--validation"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["validation"]["messages"] == 0
    entries = {e["name"]: e for e in manifest["images"]}
    return {name: read_exr(out / e["exr"]) for name, e in entries.items()}, entries


def rays(eye: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Unit ray directions (H, W, 3) of `image()`'s camera at `eye`, from the scene conventions."""
    target = np.array([0.05, 0.1, -0.1])
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    t = np.tan(np.radians(FOV_Y_DEG) / 2)
    i, j = np.meshgrid(np.arange(W), np.arange(H))
    d = forward + ((2 * (i + 0.5) / W - 1) * t * W / H)[..., None] * right
    d = d + ((1 - 2 * (j + 0.5) / H) * t)[..., None] * up
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def chords(eye: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    d = rays(eye)
    with np.errstate(divide="ignore"):
        t0, t1 = (BOX_MIN - eye) / d, (BOX_MAX - eye) / d
    t_near = np.maximum(np.minimum(t0, t1).max(-1), 0.0)
    return np.maximum(np.maximum(t0, t1).min(-1) - t_near, 0.0)


@pytest.mark.parametrize(
    "eye",
    [[2.6, 1.4, 3.3], [0.2, 0.1, 0.3]],
    ids=["outside", "inside the box"],
)
def test_fragment_technique_matches_the_closed_form(
    runner: Path, tmp_path: Path, eye: list[float]
) -> None:
    pixels, manifest = render(
        runner, tmp_path, [image("compute", "compute", eye), image("fragment", "fragment", eye)]
    )
    expected = np.exp(-DENSITY * chords(np.array(eye)))
    for name in ("compute", "fragment"):
        got = pixels[name][..., 0]  # background red is 1: rgb = T
        assert np.max(np.abs(got - expected) / expected) < 1e-5, name
    assert manifest["fragment"]["samples"] == manifest["compute"]["samples"]
    if eye[0] < 1:  # inside: every ray starts in the medium
        assert np.all(expected < 1)


def test_slices_converge_to_the_closed_form(runner: Path, tmp_path: Path) -> None:
    eye = [2.6, 1.4, 3.3]
    counts = (32, 128, 512)
    images = [image(f"s{n}", "slices", eye, render={"steps": n}) for n in counts]
    pixels, manifest = render(runner, tmp_path, images)
    c = chords(np.array(eye))
    expected = np.exp(-DENSITY * c)
    inner = c > 0.3
    errors = [float(np.abs(pixels[f"s{n}"][..., 0] - expected)[inner].mean()) for n in counts]
    # Each ray's segments cover its chord to within one slice spacing at either end, so the
    # mean error falls about as 1 / slices.
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 5e-3
    assert errors[0] / errors[2] > 6
    # Outside the box nothing is drawn: the background shows, with alpha 0.
    outside = c == 0
    assert np.allclose(pixels["s128"][outside], [1.0, 0.8, 0.6, 0.0])
    assert manifest["s128"]["samples"] > 0


def fire_ramp() -> list[list[float]]:
    stops = np.array(
        [
            [0.0, 6.0, 5.0, 3.0, 1.0],
            [0.3, 3.0, 1.4, 0.3, 0.9],
            [0.6, 0.9, 0.2, 0.04, 0.5],
            [0.9, 0.05, 0.04, 0.04, 0.1],
            [1.0, 0.0, 0.0, 0.0, 0.0],
        ]
    )
    u = (np.arange(256) + 0.5) / 256
    return np.stack([np.interp(u, stops[:, 0], stops[:, k]) for k in range(1, 5)], -1).tolist()


def test_the_three_techniques_agree_on_the_fireball(runner: Path, tmp_path: Path) -> None:
    base = image(
        "x",
        "compute",
        [0.3, 0.4, 3.4],
        width=160,
        height=160,
        volume={
            "bounds_min": [-1, -1, -1],
            "bounds_max": [1, 1, 1],
            "density": 4.0,
            "lut": "gradient",
            "noise_freq": 2.0,
            "noise_amp": 0.6,
            "distance_scale": 0.75,
            "time": 3.5,
            "time_scale": [0.0, 0.7, 0.0],
        },
        render={"steps": 512, "mode": "emission-absorption"},
    )
    base["shader"]["defines"]["VKVOL_VOLUME_KIND"] = "2"
    images = []
    for technique in SOURCES:
        spec = copy.deepcopy(base)
        spec["name"] = technique
        spec["technique"] = technique
        spec["shader"]["source"] = SOURCES[technique]
        images.append(spec)
    pixels, _ = render(runner, tmp_path, images, luts={"gradient": fire_ramp()})
    assert pixels["compute"][..., 3].max() > 0.9
    names = list(SOURCES)
    for a in range(3):
        for b in range(a + 1, 3):
            ref = np.ascontiguousarray(pixels[names[a]][..., :3])
            test = np.ascontiguousarray(pixels[names[b]][..., :3])
            _, mean_flip, _ = flip_evaluator.evaluate(ref, test, "HDR")
            assert mean_flip < 0.01, (names[a], names[b], mean_flip)
    assert np.array_equal(pixels["compute"], pixels["fragment"])


def test_a_technique_with_the_wrong_stages_is_named(runner: Path, tmp_path: Path) -> None:
    spec = image("bad", "fragment", [2.6, 1.4, 3.3])
    spec["shader"]["source"] = SOURCES["compute"]
    (tmp_path / "job.json").write_text(json.dumps({"version": 2, "images": [spec]}))
    done = subprocess.run(
        [str(runner), "render", str(tmp_path / "job.json"), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert "images[0].shader: technique fragment needs a vertex and a fragment shader" in (
        done.stderr
    )
