"""Steps sized by the max grid's majorant (`render.step_mode = "majorant"`,
`VKVOL_STEP_BY_MAJORANT`): renders converge to the exact image as `optical_step` is refined,
leave empty cells unsampled, and a ray that reaches its cap of `render.steps` with medium left
is reported (as is a ray whose chord a step length cannot cover in `render.steps`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from support.jobs import job_of, texture_image
from support.runner import RenderJob, RenderScene, run_cli
from vkvol.bake import max_grid
from vkvol.cpu.closed_form import closed_form_image
from vkvol.metrics import compare
from vkvol.scene import load_scene

# A blob of density in one corner of the box and a thin haze over a slab of it (f32 voxels, so
# that the filter is exact): uneven, so that majorant steps have something to size.
SCENE = """
[camera]
eye = [0.4, 0.3, 3.2]
target = [0.0, 0.0, 0.0]
fov_y_deg = 42.0

[image]
width = 48
height = 48

[volume]
kind = "texture"
file = "blob.raw"
dims = [40, 40, 40]
type = "f32"
bounds = [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]
density = 12.0
color = [1.0, 0.8, 0.6]
empty_space_skipping = true

[render]
step_mode = "majorant"
steps = 4096
"""


def _scene(folder: Path) -> Path:
    n = 40
    centres = (np.arange(n) + 0.5) / n * 2 - 1
    z, y, x = np.meshgrid(centres, centres, centres, indexing="ij")  # x fastest in memory
    blob = np.clip(1 - np.sqrt((x - 0.3) ** 2 + (y + 0.2) ** 2 + (z - 0.1) ** 2) / 0.5, 0, 1)
    haze = np.where(y > 0.4, 0.03 * (1 + np.sin(7 * x) * np.cos(5 * z)), 0.0)
    (blob**2 + haze).astype("<f4").tofile(folder / "blob.raw")
    path = folder / "blob.toml"
    path.write_text(SCENE, encoding="utf-8")
    return path


def test_majorant_steps_converge_to_the_exact_image(
    render_scene: RenderScene, tmp_path: Path
) -> None:
    """A quarter of the optical step takes about four times the steps in every occupied cell:
    the error falls at least 6x each time (h^2 would be 16x; each cell's count is rounded up
    to a whole step, which weighs most at the coarse end)."""
    path = _scene(tmp_path)
    reference = closed_form_image(load_scene(path))
    errors, samples = [], []
    for optical_step in (0.4, 0.1, 0.025):
        done = render_scene(path, f"render.optical_step={optical_step}")
        errors.append(compare(reference, done.pixels(), "hdr"))
        samples.append(done.entry().samples)
        assert done.entry().capped_rays == 0
    rmse = [e.rmse for e in errors]
    assert rmse[0] > 6 * rmse[1] > 36 * rmse[2], rmse
    assert errors[2].max_abs < 1e-3, errors[2]
    assert samples[0] < samples[1] < samples[2]
    assert all(e.nan == 0 and e.inf == 0 for e in errors)


def test_empty_cells_take_no_samples_and_show_the_background(
    render_scene: RenderScene, tmp_path: Path
) -> None:
    path = _scene(tmp_path)
    done = render_scene(path, 'render.mode="absorption"', "render.optical_step=0.2")
    pixels = done.pixels()
    untouched = pixels[..., 3] == 0.0
    assert 0.05 < untouched.mean() < 0.9, untouched.mean()
    assert np.all(pixels[untouched][:, :3] == 1.0)  # the white background exactly


def test_a_ray_that_reaches_the_cap_with_medium_left_is_reported(
    render_scene: RenderScene, tmp_path: Path
) -> None:
    path = _scene(tmp_path)
    capped = run_cli(
        "render", path, "--out", tmp_path / "capped", "--set", "render.steps=3",
        "--set", "render.optical_step=0.05",
    )  # fmt: skip
    assert capped.returncode == 0, capped.describe()
    assert "ray(s) reached render.steps with part of their chord unsampled" in capped.stderr
    strict = run_cli(
        "render", path, "--out", tmp_path / "strict", "--strict", "--set", "render.steps=3",
        "--set", "render.optical_step=0.05",
    )  # fmt: skip
    assert strict.returncode != 0 and "reached render.steps" in strict.stderr
    enough = render_scene(path, "render.optical_step=0.05")
    assert enough.entry().capped_rays == 0


def test_length_steps_report_rays_capped_by_the_step_count(
    render_scene: RenderScene, tmp_path: Path
) -> None:
    path = _scene(tmp_path)
    sets = ['render.step_mode="length"', "render.step_length=0.01"]
    assert render_scene(path, *sets, "render.steps=400").entry().capped_rays == 0
    capped = run_cli(
        "render", path, "--out", tmp_path / "capped", *("--set", sets[0]), *("--set", sets[1]),
        "--set", "render.steps=50",
    )  # fmt: skip
    assert capped.returncode == 0, capped.describe()
    assert "ray(s) reached render.steps" in capped.stderr


def test_majorant_steps_keep_the_density_of_rays_that_graze_a_face(
    render_job: RenderJob, tmp_path: Path
) -> None:
    """The near half of a cube of density; the middle row of the image runs along the box's top
    face, tilted down by about a float's rounding of it, so that a chord can start a rounding
    outside the grid on the axis it leaves along: the walk must keep the cell's medium."""
    volume = np.ones((32, 32, 32), np.float32)
    volume[:16] = 0  # z < 0
    volume.tofile(tmp_path / "v.raw")
    grid = max_grid(volume)
    grid.astype(np.float32).tofile(tmp_path / "g.raw")
    textures = {
        "v": {"path": str(tmp_path / "v.raw"), "dims": [32, 32, 32], "type": "f32"},
        "g": {"path": str(tmp_path / "g.raw"), "dims": list(grid.shape[::-1]), "type": "f32"},
    }
    for dy in (0.0, 1.2e-7, 1e-6):
        camera = {"eye": [0.3, 1.0, 4.0], "target": [0.3, 1.0 - dy, -100.0], "fov_y_deg": 20}
        images = []
        for name, majorant in (("plain", False), ("majorant", True)):
            image = texture_image(name, "v", [[-1, -1, -1], [1, 1, 1]])
            image.update(width=9, height=9, camera=camera)
            image["render"]["steps"] = 256
            if majorant:
                image["render"].update(steps=4096, optical_step=0.05)
                defines = image["shader"]["defines"]
                defines.update(VKVOL_FEATURE_EMPTY_SPACE_SKIP="1", VKVOL_STEP_BY_MAJORANT="1")
                image["volume"]["skip_grid"] = "g"
            images.append(image)
        done = render_job(job_of(*images, textures=textures))
        plain, majorant = done.pixels("plain"), done.pixels("majorant")
        assert plain[:, :, 3].max() > 0.8  # the rays cross the density
        assert np.abs(plain - majorant).max() < 1e-3, dy
