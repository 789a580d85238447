"""The raster techniques over one volume function, against the closed form of the homogeneous
box: the talk's RayMarchPS on the box's back faces ("fragment") from outside the box and from
inside it, sample for sample the compute marcher's; and view-aligned slices blended back to
front ("slices"), whose error falls about as 1 / slices, the background showing outside."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from support.jobs import image_spec, job_of
from support.oracle import chord_length, job_rays
from support.runner import RenderJob

BOX_MIN = [-1.0, -0.7, -0.8]
BOX_MAX = [1.1, 0.9, 0.6]
DENSITY = 1.3
W, H = 64, 48
BACKGROUND = [1.0, 0.8, 0.6, 1.0]


def image(name: str, technique: str, eye: list[float], **changes: Any) -> dict[str, Any]:
    """The box in absorption mode over a coloured background, seen from `eye`."""
    spec = image_spec(
        name,
        technique=technique,
        width=W,
        height=H,
        camera={"eye": eye, "target": [0.05, 0.1, -0.1], "fov_y_deg": 50.0},
        volume={"bounds_min": BOX_MIN, "bounds_max": BOX_MAX, "density": DENSITY},
        render={"steps": 64, "mode": "absorption", "background": BACKGROUND},
    )
    for key, value in changes.items():
        spec[key] = {**spec.get(key, {}), **value} if isinstance(value, dict) else value
    return spec


def chords(eye: list[float]) -> npt.NDArray[np.float64]:
    """The chord of every pixel's ray through the box (the oracle's)."""
    origin, directions = job_rays(image("rays", "compute", eye))
    return chord_length(origin, directions, BOX_MIN, BOX_MAX)


@pytest.mark.parametrize(
    "eye",
    [[2.6, 1.4, 3.3], [0.2, 0.1, 0.3]],
    ids=["outside", "inside the box"],
)
def test_fragment_technique_matches_the_closed_form(
    render_job: RenderJob, eye: list[float]
) -> None:
    done = render_job(job_of(image("compute", "compute", eye), image("fragment", "fragment", eye)))
    pixels, entries = done.all_pixels(), done.entries
    expected = np.exp(-DENSITY * chords(eye))
    for name in ("compute", "fragment"):
        got = pixels[name][..., 0]  # background red is 1: rgb = T
        assert np.max(np.abs(got - expected) / expected) < 1e-5, name
    assert entries["fragment"].samples == entries["compute"].samples
    assert entries["fragment"].technique == "fragment"
    if eye[0] < 1:  # inside: every ray starts in the medium
        assert np.all(expected < 1)


def test_slices_converge_to_the_closed_form(render_job: RenderJob) -> None:
    eye = [2.6, 1.4, 3.3]
    counts = (32, 128, 512)
    images = [image(f"s{n}", "slices", eye, render={"steps": n}) for n in counts]
    done = render_job(job_of(*images))
    pixels = done.all_pixels()
    c = chords(eye)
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
    assert outside.sum() > 100
    assert np.allclose(pixels["s128"][outside], [*BACKGROUND[:3], 0.0])
    assert done.entry("s128").samples > 0
