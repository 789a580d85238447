"""Accurate anywhere in a game world: a volume 1e5 units from the world origin renders as
exactly as the same volume at the origin (DESIGN.md, numerics: the shaders see positions in the
volume's own frame, formed in fp64 on the host).

The homogeneous box is held to its closed form on every pixel (the oracle's fp64 chord in world
coordinates), for boxes from 0.1 to 100 units placed up to 1e5 from the origin, seen from
outside, from a face's plane and from inside, with the compute and fragment marchers; the slices,
which quantise the chord, are held to the same box at the origin. Procedural volumes, a user
function and opaque planes moved by 1e5 look as they do at the origin."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
import tomli_w
from support.jobs import image_spec, job_of
from support.oracle import absorbing_box_image, pixel_rays, transmittance_error
from support.paths import SCENES
from support.runner import RenderJob, RenderScene
from support.scenes import moved_raw
from vkvol.metrics import compare

Array = npt.NDArray[np.float64]

RGB_RELATIVE_TOLERANCE = 1e-5  # the bound the box meets at the origin (test_homogeneous_box.py)
ALPHA_ABSOLUTE_TOLERANCE = 1e-5
BACKGROUND = [1.0, 0.8, 0.6, 1.0]
W, H = 64, 48
# The box's half extents in units of its size, and the placements: (size, centre), each
# far placement's twin at the origin. The far corners reach +-1e5.
HALF_EXTENT = np.array([0.75, 0.5, 0.6])
PLACEMENTS = {
    "small": (0.1, (99999.925, -54321.123, 31415.9265)),
    "unit": (1.0, (-99999.25, 99999.5, -77777.7)),
    "large": (100.0, (-12345.678, 99950.0, -99940.0)),
}
# Cameras relative to the box centre, in units of the size: eye, target, vertical field of view.
# "face" puts the eye exactly on the plane of the box's top face (the same fp64 number), outside
# the box beside it, so rows of rays run just inside and just outside that plane.
CAMERAS = {
    "outside": ((1.75, 1.3, 2.2), (0.4, -0.25, -0.05), 42.0),
    "face": ((1.6, 0.5, 1.9), (0.0, -0.1, 0.0), 50.0),
    "inside": ((0.3, -0.2, 0.25), (-0.5, 0.1, -1.0), 70.0),
}


@dataclass(frozen=True)
class Case:
    name: str
    size: float
    centre: tuple[float, float, float]
    camera: str

    def bounds(self) -> tuple[list[float], list[float]]:
        c, h = np.array(self.centre), HALF_EXTENT * self.size
        return (c - h).tolist(), (c + h).tolist()

    def eye_and_target(self) -> tuple[list[float], list[float], float]:
        eye_offset, target_offset, fov = CAMERAS[self.camera]
        c = np.array(self.centre)
        eye = (c + np.array(eye_offset) * self.size).tolist()
        if self.camera == "face":
            eye[1] = self.bounds()[1][1]  # on the top face's plane, exactly
        target = (c + np.array(target_offset) * self.size).tolist()
        return eye, target, fov

    def density(self) -> float:
        return 1.5 / self.size  # optical depths of order 1 whatever the size


def cases() -> list[Case]:
    found = []
    for placement, (size, centre) in PLACEMENTS.items():
        for camera in CAMERAS:
            found.append(Case(f"{placement}-{camera}-far", size, centre, camera))
            found.append(Case(f"{placement}-{camera}-origin", size, (0.0, 0.0, 0.0), camera))
    return found


def case_image(case: Case, technique: str) -> dict[str, Any]:
    lo, hi = case.bounds()
    eye, target, fov = case.eye_and_target()
    return image_spec(
        case.name,
        technique=technique,
        width=W,
        height=H,
        camera={"eye": eye, "target": target, "fov_y_deg": fov},
        volume={"bounds_min": lo, "bounds_max": hi, "density": case.density()},
        render={
            "steps": 256 if technique == "slices" else 64,
            "mode": "absorption",
            "background": BACKGROUND,
        },
    )


def closed_form(case: Case) -> tuple[Array, Array]:
    """The expected RGBA image of the case in fp64 world coordinates, and each pixel's chord."""
    eye, target, fov = case.eye_and_target()
    expected, overlap = absorbing_box_image(
        eye, target, [0.0, 1.0, 0.0], fov, W, H, case.bounds(), case.density(), BACKGROUND
    )
    return expected, np.maximum(0.0, overlap)


def test_the_cases_see_the_box_as_described() -> None:
    # Guards the cases: outside and on the face plane some rays hit and some miss, from inside
    # all hit; the face camera's rows meet the plane from both sides.
    for case in cases():
        _, length = closed_form(case)
        hit = length > 0
        if case.camera == "inside":
            assert hit.all(), case
        else:
            assert 0.1 < hit.mean() < 0.9, (case, hit.mean())
        assert length.max() > 0.5 * case.size, case
        if case.camera == "face":
            eye, target, fov = case.eye_and_target()
            _, directions = pixel_rays(eye, target, [0.0, 1.0, 0.0], fov, W, H)
            rising = directions[..., 1] > 0  # rays leaving the top face's plane upwards
            assert rising.any() and (~rising).any(), case
            assert not hit[rising].any(), "a ray above the top face's plane cannot reach the box"


@pytest.mark.parametrize("technique", ["compute", "fragment"])
def test_the_box_matches_its_closed_form_anywhere(render_job: RenderJob, technique: str) -> None:
    all_cases = cases()
    pixels = render_job(job_of(*(case_image(c, technique) for c in all_cases))).all_pixels()
    failures = []
    for case in all_cases:
        expected, _ = closed_form(case)
        error = transmittance_error(
            pixels[case.name], expected, RGB_RELATIVE_TOLERANCE, ALPHA_ABSOLUTE_TOLERANCE
        )
        if error:
            failures.append(f"{case.name}: {error}")
    assert not failures, "\n".join(failures)


def test_slices_far_away_are_the_slices_at_the_origin(render_job: RenderJob) -> None:
    all_cases = [c for c in cases() if c.camera != "inside"]  # slices are cut in front of the eye
    pixels = render_job(job_of(*(case_image(c, "slices") for c in all_cases))).all_pixels()
    for case in all_cases:
        if case.name.endswith("-far"):
            twin = pixels[case.name.replace("-far", "-origin")]
            far = pixels[case.name]
            assert (twin[..., 3] > 0.1).sum() > 100, case  # the slices draw the box
            np.testing.assert_allclose(far, twin, rtol=0, atol=1e-5, err_msg=case.name)


OFFSET = np.array([98765.4321, -99999.123, 61234.5678])  # not round: the move is rounded


def moved_scene(scene: Path, folder: Path, offset: Array) -> Path:
    """SCENE with everything in it (camera, bounds, opaque planes) moved by OFFSET, written to
    FOLDER; the user function's file named by absolute path."""
    with open(scene, "rb") as file:
        raw = moved_raw(tomllib.load(file), offset)
    volume = raw["volume"]
    if "source" in volume:
        volume["source"] = str((scene.parent / volume["source"]).resolve())
    raw.pop("sweep", None)
    path = folder / scene.name
    folder.mkdir(parents=True, exist_ok=True)
    path.write_text(tomli_w.dumps(raw), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    "scene", ["fireball", "explosion", "flame", "user-volume", "box-cut-by-plane"]
)
def test_a_scene_moved_by_1e5_looks_as_at_the_origin(
    render_scene: RenderScene, tmp_path: Path, scene: str
) -> None:
    original = SCENES / f"{scene}.toml"
    size = ("image.width=96", "image.height=96")
    at_origin = render_scene(original, *size).pixels()
    moved = render_scene(moved_scene(original, tmp_path / "moved", OFFSET), *size).pixels()
    assert at_origin[..., 3].max() > 0.2  # something is drawn
    errors = compare(at_origin, moved)
    assert errors.flip <= 0.001, errors
    assert errors.max_abs <= 1e-3 * max(float(at_origin[..., :3].max()), 1.0), errors
