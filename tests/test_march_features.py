"""The marcher's features against closed forms, run through the runner with validation on.

Each feature is a define: the tests render the same homogeneous box with a feature on and off and
compare with fp64 references computed from the scene conventions alone.
"""

from __future__ import annotations

import copy
import json
import re
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from support import REPO_ROOT, read_exr

SHADERS = REPO_ROOT / "shaders"
EYE = np.array([2.2, 1.3, 3.1])
TARGET = np.array([0.1, 0.0, 0.0])
UP = np.array([0.0, 1.0, 0.0])
FOV_Y_DEG = 38.0
BOX_MIN = np.array([-1.0, -0.7, -0.8])
BOX_MAX = np.array([1.1, 0.9, 0.6])
WIDTH, HEIGHT = 48, 36


def box_image(name: str, defines: dict[str, str], **sections: dict[str, Any]) -> dict[str, Any]:
    image: dict[str, Any] = {
        "name": name,
        "shader": {
            "source": str(SHADERS / "techniques" / "march.comp.glsl"),
            "include_dirs": [str(SHADERS / "include"), str(SHADERS)],
            "defines": {"VKVOL_VOLUME_KIND": "1", **defines},
        },
        "width": WIDTH,
        "height": HEIGHT,
        "camera": {
            "eye": EYE.tolist(),
            "target": TARGET.tolist(),
            "up": UP.tolist(),
            "fov_y_deg": FOV_Y_DEG,
        },
        "volume": {
            "bounds_min": BOX_MIN.tolist(),
            "bounds_max": BOX_MAX.tolist(),
            "density": 1.3,
            "color": [0.9, 0.6, 0.3],
        },
        "render": {"steps": 64, "mode": "absorption"},
    }
    for key, values in sections.items():
        image[key] = {**image.get(key, {}), **values}
    return image


def render(
    runner: Path, tmp_path: Path, images: list[dict[str, Any]]
) -> tuple[dict[str, npt.NDArray[np.float32]], dict[str, Any]]:
    job = tmp_path / "job.json"
    job.write_text(json.dumps({"version": 2, "images": images}))
    out = tmp_path / "out"
    done = subprocess.run(
        [str(runner), "render", str(job), "--out", str(out), "--validation"],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert done.returncode == 0, done.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["validation"]["messages"] == 0
    pixels = {entry["name"]: read_exr(out / entry["exr"]) for entry in manifest["images"]}
    return pixels, {entry["name"]: entry for entry in manifest["images"]}


def rays() -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Unit ray directions (H, W, 3) per the scene conventions, and the eye."""
    forward = (TARGET - EYE) / np.linalg.norm(TARGET - EYE)
    right = np.cross(forward, UP)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    tan_half = np.tan(np.radians(FOV_Y_DEG) / 2)
    i, j = np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT))
    u = (i + 0.5) / WIDTH
    v = (j + 0.5) / HEIGHT
    d = (
        forward
        + ((2 * u - 1) * tan_half * WIDTH / HEIGHT)[..., None] * right
        + ((1 - 2 * v) * tan_half)[..., None] * true_up
    )
    return d / np.linalg.norm(d, axis=-1, keepdims=True), EYE


def slab(
    origin: npt.NDArray[np.float64], d: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (BOX_MIN - origin) / d
        t1 = (BOX_MAX - origin) / d
    t_near = np.maximum(np.nan_to_num(np.minimum(t0, t1), nan=-np.inf).max(-1), 0.0)
    t_far = np.nan_to_num(np.maximum(t0, t1), nan=np.inf).min(-1)
    return t_near, t_far


def chord() -> npt.NDArray[np.float64]:
    d, eye = rays()
    t_near, t_far = slab(eye, d)
    return np.maximum(t_far - t_near, 0.0)


def test_step_by_length_is_exact_for_a_homogeneous_box(runner: Path, tmp_path: Path) -> None:
    # A step of 0.07 does not divide the chords: the last, shorter segment must be integrated
    # with its own length. steps caps the samples per ray: 64 * 0.07 > the longest chord.
    images = [
        box_image("length", {"VKVOL_STEP_BY_LENGTH": "1"}, render={"step_length": 0.07}),
        box_image("capped", {"VKVOL_STEP_BY_LENGTH": "1"}, render={"step_length": 0.001}),
    ]
    pixels, manifest = render(runner, tmp_path, images)
    expected = np.exp(-1.3 * chord())
    hits = chord() > 0
    got = pixels["length"][..., 0]
    assert np.max(np.abs(got - expected) / expected) < 1e-5
    # With the cap the ray stops after 64 * 0.001 = 0.064 units.
    capped = pixels["capped"][..., 0][hits]
    assert np.allclose(capped, np.exp(-1.3 * np.minimum(chord()[hits], 0.064)), rtol=1e-5)
    # Samples per ray: ceil(chord / step), at most 64 (fp32 rounding may move a few by one).
    for name, step in (("length", 0.07), ("capped", 0.001)):
        wanted = np.minimum(np.ceil(chord()[hits] / step), 64).sum()
        assert abs(manifest[name]["samples"] - wanted) <= 0.001 * wanted


def test_early_exit_stops_rays_and_bounds_the_error(runner: Path, tmp_path: Path) -> None:
    dense = {"density": 6.0}
    images = [
        box_image("full", {}, volume=dense, render={"mode": "emission-absorption"}),
        box_image(
            "early",
            {"VKVOL_FEATURE_EARLY_EXIT": "1"},
            volume=dense,
            render={"mode": "emission-absorption", "early_exit": 0.9},
        ),
    ]
    pixels, manifest = render(runner, tmp_path, images)
    full, early = pixels["full"], pixels["early"]
    assert manifest["early"]["samples"] < 0.7 * manifest["full"]["samples"]
    # A ray stops once its opacity reaches 0.9, so it misses at most 1 - 0.9 of its light.
    assert np.all(np.abs(full - early) <= 0.1 + 1e-6)
    assert np.all(early[..., 3] <= full[..., 3] + 1e-6)
    stopped = full[..., 3] > 0.95
    assert stopped.sum() > 50
    assert np.all(early[..., 3][stopped] >= 0.9 - 1e-6)


def test_jitter_is_deterministic_per_seed_and_exact_in_a_box(runner: Path, tmp_path: Path) -> None:
    # In a homogeneous box every offset gives the exact transmittance, so the jittered image
    # must match the closed form for any seed, and the same seed must give the same bytes.
    jitter = {"VKVOL_FEATURE_JITTER": "1"}
    images = [
        box_image("a", jitter, render={"steps": 4, "seed": 7}),
        box_image("b", jitter, render={"steps": 4, "seed": 7}),
        box_image("c", jitter, render={"steps": 4, "seed": 8}),
    ]
    pixels, _ = render(runner, tmp_path, images)
    assert np.array_equal(pixels["a"], pixels["b"])
    expected = np.exp(-1.3 * chord())
    for name in "ac":
        assert np.max(np.abs(pixels[name][..., 0] - expected) / expected) < 1e-5


def test_classic_loop_with_opacity_correction_matches_the_closed_form(
    runner: Path, tmp_path: Path
) -> None:
    classic = {"VKVOL_COMPOSITING_CLASSIC": "1"}
    corrected = {**classic, "VKVOL_FEATURE_OPACITY_CORRECTION": "1"}
    fp16 = {**corrected, "VKVOL_CLASSIC_FP16": "1"}
    reference_step = {"reference_step": 0.01}
    images = [
        box_image("corrected", corrected, render=reference_step),
        box_image("uncorrected", classic, render=reference_step),
        box_image("fp16", fp16, render=reference_step),
    ]
    pixels, _ = render(runner, tmp_path, images)
    c = chord()
    expected = np.exp(-1.3 * c)
    hits = c > 0.05

    def relative_error(name: str) -> float:
        return float(np.max(np.abs(pixels[name][..., 0] - expected)[hits] / expected[hits]))

    assert relative_error("corrected") < 1e-4
    # Without the correction each of the 64 samples has the opacity of a 0.01 step, whatever
    # its real length: the transmittance is exp(-1.3 * 0.01 * 64) on every hit pixel.
    assert np.allclose(pixels["uncorrected"][..., 0][hits], np.exp(-1.3 * 0.64), rtol=1e-4)
    assert relative_error("uncorrected") > 0.1
    # The talk's half4 accumulator: each of the 64 roundings to fp16 moves the opacity by at most
    # half an ulp (2^-12 relative), so it stays within 64 * 2^-12 of the fp32 loop, but no closer
    # than fp16 allows.
    alpha_error = np.abs(pixels["fp16"][..., 3] - pixels["corrected"][..., 3])[hits]
    assert 2.0**-12 < alpha_error.max() < 64 * 2.0**-12


def single_scattering_reference(
    steps: int, shadow_steps: int, density: float, light: npt.NDArray[np.float64], albedo: float
) -> npt.NDArray[np.float64]:
    """fp64 radiance of the lit box (no emission) with exact shadow chords, by a fine quadrature."""
    d, eye = rays()
    t_near, t_far = slab(eye, d)
    span = np.maximum(t_far - t_near, 0.0)
    n = 2048
    s = (np.arange(n) + 0.5) / n
    t = t_near[..., None] + s * span[..., None]
    points = eye + t[..., None] * d[..., None, :]
    with np.errstate(divide="ignore"):
        exit_t = np.where(
            light > 0,
            (BOX_MAX - points) / light,
            np.where(light < 0, (BOX_MIN - points) / light, np.inf),
        ).min(-1)
    light_transmittance = np.exp(-density * exit_t)
    view_transmittance = np.exp(-density * t * 0 - density * (s * span[..., None]))
    integrand = view_transmittance * density * albedo * light_transmittance
    return integrand.mean(-1) * span


def test_shadows_match_an_fp64_single_scattering_reference(runner: Path, tmp_path: Path) -> None:
    light = np.array([0.3, 1.0, 0.4])
    light /= np.linalg.norm(light)
    lighting = {
        "direction": light.tolist(),
        "color": [1.0, 1.0, 1.0],
        "ambient": 0.0,
        "albedo": 0.8,
        "shadow_steps": 32,
    }
    lit = {"VKVOL_FEATURE_LIGHTING": "1"}
    shadowed = {**lit, "VKVOL_FEATURE_SHADOWS": "1"}
    common = {"render": {"steps": 256, "mode": "emission-absorption"}}
    volume = {"color": [0.0, 0.0, 0.0]}
    images = [
        box_image("shadowed", shadowed, lighting=lighting, volume=volume, **common),
        box_image("unshadowed", lit, lighting=lighting, volume=volume, **common),
    ]
    pixels, manifest = render(runner, tmp_path, images)
    expected = single_scattering_reference(256, 32, 1.3, light, 0.8)
    hits = chord() > 0.2
    got = pixels["shadowed"][..., 0]
    assert np.max(np.abs(got - expected)[hits] / expected[hits]) < 2e-3
    assert np.all(pixels["shadowed"][..., 0][hits] < pixels["unshadowed"][..., 0][hits])
    assert manifest["shadowed"]["samples"] == manifest["unshadowed"]["samples"] * 33


def spirv_instructions(runner: Path, tmp_path: Path, name: str, defines: list[str]) -> list[str]:
    spv = tmp_path / f"{name}.spv"
    args = [str(runner), "compile", str(SHADERS / "techniques" / "march.comp.glsl")]
    args += ["-I", str(SHADERS / "include"), "-I", str(SHADERS), "-o", str(spv)]
    for define in defines:
        args += ["-D", define]
    done = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    text = subprocess.run(
        ["spirv-dis", "--raw-id", str(spv)], capture_output=True, text=True, check=True
    ).stdout
    return [line.strip() for line in text.splitlines() if re.match(r"\s*(%\S+ = )?Op", line)]


@pytest.mark.parametrize("kind", ["1", "2"])
def test_a_feature_left_off_is_not_in_the_module(runner: Path, tmp_path: Path, kind: str) -> None:
    base = [f"VKVOL_VOLUME_KIND={kind}", "VKVOL_FEATURE_LIGHTING=1"]
    plain = spirv_instructions(runner, tmp_path, "plain", base)
    shadowed = spirv_instructions(runner, tmp_path, "shadowed", [*base, "VKVOL_FEATURE_SHADOWS=1"])
    loops = [sum(op.startswith("OpLoopMerge") for op in module) for module in (plain, shadowed)]
    # The shadow march is the extra loops: chunks, and the chunk unrolled VKVOL_MARCH_UNROLL times
    # (glslang keeps [[unroll]] loops as loops with an unroll hint).
    assert loops[1] == loops[0] + 2, loops
    assert len(plain) < len(shadowed)
    minimal = spirv_instructions(runner, tmp_path, "minimal", [f"VKVOL_VOLUME_KIND={kind}"])
    assert len(minimal) < len(plain)  # no lighting code either


def test_features_copy_nothing_between_images(runner: Path, tmp_path: Path) -> None:
    """Images with different defines in one job get one module each, compiled once."""
    first = box_image("one", {})
    second = copy.deepcopy(first)
    second["name"] = "two"
    second["volume"]["density"] = 0.4  # a push constant: same module
    third = box_image("three", {"VKVOL_FEATURE_JITTER": "1"})
    job = tmp_path / "job.json"
    job.write_text(json.dumps({"version": 2, "images": [first, second, third]}))
    done = subprocess.run(
        [str(runner), "render", str(job), "--out", str(tmp_path / "out"), "--validation"],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert done.returncode == 0, done.stderr
    events = [json.loads(line) for line in done.stdout.splitlines()]
    assert [e["event"] for e in events].count("compiled") == 2
    expected = np.exp(-0.4 * chord())
    got = read_exr(tmp_path / "out" / "two.exr")[..., 0]
    assert np.max(np.abs(got - expected) / expected) < 1e-5
