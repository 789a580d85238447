"""The marcher's features against closed forms, rendered by the runner with validation on.

Each feature is a define: the tests render one homogeneous box with a feature on and off and
compare with fp64 references from the tests' oracle (support.oracle) alone: stepping by length
(and its cap), early exit, jitter, the classic loop with and without opacity correction (and its
fp16 accumulator), lit single scattering with shadows, and one module per permutation.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import numpy.typing as npt
from support.jobs import image_spec, job_of
from support.oracle import chord, job_rays
from support.runner import RenderJob
from vkvol.job.manifest import CompiledEvent

EYE = [2.2, 1.3, 3.1]
BOX_MIN = np.array([-1.0, -0.7, -0.8])
BOX_MAX = np.array([1.1, 0.9, 0.6])
WIDTH, HEIGHT = 48, 36
Pixels = dict[str, npt.NDArray[np.float32]]


def box_image(name: str, defines: dict[str, str], **sections: dict[str, Any]) -> dict[str, Any]:
    image = image_spec(
        name,
        defines=defines,
        width=WIDTH,
        height=HEIGHT,
        camera={"eye": EYE, "target": [0.1, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov_y_deg": 38.0},
        volume={"bounds_min": BOX_MIN.tolist(), "bounds_max": BOX_MAX.tolist(), "density": 1.3,
                "color": [0.9, 0.6, 0.3]},
        render={"steps": 64, "mode": "absorption"},
    )  # fmt: skip
    for key, values in sections.items():
        image[key] = {**image.get(key, {}), **values}
    return image


def render(render_job: RenderJob, images: list[dict[str, Any]]) -> tuple[Pixels, dict[str, Any]]:
    """The images' pixels and manifest entries, by name."""
    done = render_job(job_of(*images))
    return done.all_pixels(), done.entries


def rays() -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Unit ray directions (H, W, 3) of box_image's camera, and the eye (the oracle's)."""
    eye, directions = job_rays(box_image("rays", {}))
    return directions, eye


def slab(
    origin: npt.NDArray[np.float64], d: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(t_enter, t_exit) of each ray through the box (the oracle's clipping)."""
    return chord(origin, d, BOX_MIN, BOX_MAX)


def chord_lengths() -> npt.NDArray[np.float64]:
    d, eye = rays()
    t_near, t_far = slab(eye, d)
    return np.maximum(t_far - t_near, 0.0)


def test_step_by_length_is_exact_for_a_homogeneous_box(render_job: RenderJob) -> None:
    # A step of 0.07 does not divide the chords: the last, shorter segment must be integrated
    # with its own length. steps caps the samples per ray: 64 * 0.07 > the longest chord.
    images = [
        box_image("length", {"VKVOL_STEP_BY_LENGTH": "1"}, render={"step_length": 0.07}),
        box_image("capped", {"VKVOL_STEP_BY_LENGTH": "1"}, render={"step_length": 0.001}),
    ]
    pixels, manifest = render(render_job, images)
    expected = np.exp(-1.3 * chord_lengths())
    hits = chord_lengths() > 0
    got = pixels["length"][..., 0]
    assert np.max(np.abs(got - expected) / expected) < 1e-5
    # With the cap the ray stops after 64 * 0.001 = 0.064 units.
    capped = pixels["capped"][..., 0][hits]
    assert np.allclose(capped, np.exp(-1.3 * np.minimum(chord_lengths()[hits], 0.064)), rtol=1e-5)
    # Samples per ray: ceil(chord / step), at most 64 (fp32 rounding may move a few by one).
    for name, step in (("length", 0.07), ("capped", 0.001)):
        wanted = np.minimum(np.ceil(chord_lengths()[hits] / step), 64).sum()
        assert abs(manifest[name].samples - wanted) <= 0.001 * wanted


def test_early_exit_stops_rays_and_bounds_the_error(render_job: RenderJob) -> None:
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
    pixels, manifest = render(render_job, images)
    full, early = pixels["full"], pixels["early"]
    assert manifest["early"].samples < 0.7 * manifest["full"].samples
    # A ray stops once its opacity reaches 0.9, so it misses at most 1 - 0.9 of its light.
    assert np.all(np.abs(full - early) <= 0.1 + 1e-6)
    assert np.all(early[..., 3] <= full[..., 3] + 1e-6)
    stopped = full[..., 3] > 0.95
    assert stopped.sum() > 50
    assert np.all(early[..., 3][stopped] >= 0.9 - 1e-6)


def test_jitter_is_deterministic_per_seed_and_exact_in_a_box(render_job: RenderJob) -> None:
    # In a homogeneous box every offset gives the exact transmittance, so the jittered image
    # must match the closed form for any seed, and the same seed must give the same bytes.
    jitter = {"VKVOL_FEATURE_JITTER": "1"}
    images = [
        box_image("a", jitter, render={"steps": 4, "seed": 7}),
        box_image("b", jitter, render={"steps": 4, "seed": 7}),
        box_image("c", jitter, render={"steps": 4, "seed": 8}),
    ]
    pixels, _ = render(render_job, images)
    assert np.array_equal(pixels["a"], pixels["b"])
    expected = np.exp(-1.3 * chord_lengths())
    for name in "ac":
        assert np.max(np.abs(pixels[name][..., 0] - expected) / expected) < 1e-5


def test_classic_loop_with_opacity_correction_matches_the_closed_form(
    render_job: RenderJob,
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
    pixels, _ = render(render_job, images)
    c = chord_lengths()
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
    # The shadow ray from each sample towards the light leaves the box at its chord's end.
    _, exit_t = chord(points, np.broadcast_to(light, points.shape), BOX_MIN, BOX_MAX)
    light_transmittance = np.exp(-density * exit_t)
    view_transmittance = np.exp(-density * (s * span[..., None]))
    integrand = view_transmittance * density * albedo * light_transmittance
    return integrand.mean(-1) * span


def test_shadows_match_an_fp64_single_scattering_reference(render_job: RenderJob) -> None:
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
    pixels, manifest = render(render_job, images)
    expected = single_scattering_reference(256, 32, 1.3, light, 0.8)
    hits = chord_lengths() > 0.2
    got = pixels["shadowed"][..., 0]
    assert np.max(np.abs(got - expected)[hits] / expected[hits]) < 2e-3
    assert np.all(pixels["shadowed"][..., 0][hits] < pixels["unshadowed"][..., 0][hits])
    assert manifest["shadowed"].samples == manifest["unshadowed"].samples * 33


def test_features_copy_nothing_between_images(render_job: RenderJob) -> None:
    """Images with different defines in one job get one module each, compiled once."""
    first = box_image("one", {})
    second = copy.deepcopy(first)
    second["name"] = "two"
    second["volume"]["density"] = 0.4  # a push constant: same module
    third = box_image("three", {"VKVOL_FEATURE_JITTER": "1"})
    done = render_job(job_of(first, second, third))
    compiled = [event for event in done.events if isinstance(event, CompiledEvent)]
    assert len(compiled) == 2 and len(done.manifest.pipelines) == 2
    assert sorted(p.images for p in done.manifest.pipelines) == [1, 2]
    expected = np.exp(-0.4 * chord_lengths())
    got = done.pixels("two")[..., 0]
    assert np.max(np.abs(got - expected) / expected) < 1e-5
