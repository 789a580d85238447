"""Empty-space skipping over a texture's baked max grid (`VKVOL_FEATURE_EMPTY_SPACE_SKIP`):
with a step length the samples stay where they were and the empty ones are left out (the same
image, fewer samples); with a step count the steps spread over the occupied cells (a better
image, fewer samples); rays that graze a face keep their density; a partial last block is mapped
by voxels; a grid that does not fit its texture is refused; the smoke renders the same."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from support.jobs import job_of, texture_image
from support.paths import SCENES
from support.runner import RenderJob, RenderScene, assert_runner_error, render_job_failing
from vkvol.bake import max_grid

SMOKE = SCENES / "smoke-texture.toml"


def _blob_and_grid(tmp_path: Path) -> dict[str, Any]:
    """A blob of density in one corner of a 64^3 grid and its coarse max grid (8^3 blocks with
    a one-voxel apron, `vkvol bake`'s): most of the box is empty."""
    n, block = 64, 8
    centres = (np.arange(n) + 0.5) / n * 2 - 1
    z, y, x = np.meshgrid(centres, centres, centres, indexing="ij")  # x fastest in memory
    blob = np.clip(1 - np.sqrt((x - 0.4) ** 2 + (y + 0.3) ** 2 + (z - 0.2) ** 2) / 0.35, 0, 1)
    blob = blob.astype(np.float32)
    raw = tmp_path / "blob.raw"
    blob.tofile(raw)
    grid = max_grid(blob, block)
    cells = n // block
    assert grid.shape == (cells,) * 3 and (grid == 0).mean() > 0.5  # most of the box is empty
    grid_raw = tmp_path / "grid.raw"
    grid.astype(np.float32).tofile(grid_raw)
    return {
        "blob": {"path": str(raw), "dims": [n, n, n], "type": "f32"},
        "grid": {"path": str(grid_raw), "dims": [cells] * 3, "type": "f32"},
    }


def _blob_image(name: str, skipping: bool, steps: int, length: bool = False) -> dict[str, Any]:
    image = texture_image(name, "blob", [[-1, -1, -1], [1, 1, 1]])
    image["render"]["steps"] = steps
    if length:
        image["shader"]["defines"]["VKVOL_STEP_BY_LENGTH"] = "1"
        image["render"]["step_length"] = 2.0 / 256
    if skipping:
        image["shader"]["defines"]["VKVOL_FEATURE_EMPTY_SPACE_SKIP"] = "1"
        image["volume"]["skip_grid"] = "grid"
    return image


def test_empty_space_skipping_with_a_step_length_gives_the_same_image_with_fewer_samples(
    render_job: RenderJob, tmp_path: Path
) -> None:
    images = [_blob_image("plain", False, 1024, True), _blob_image("skipping", True, 1024, True)]
    done = render_job(job_of(*images, textures=_blob_and_grid(tmp_path)))
    manifest = done.entries
    with_skip = done.pixels("skipping")
    without = done.pixels("plain")
    assert (without[..., 0] < 0.9).sum() > 100  # the blob is visible
    assert np.array_equal(with_skip, without)  # the same sample positions, the empty ones left out
    assert manifest["skipping"].samples < 0.5 * manifest["plain"].samples


def test_empty_space_skipping_with_a_step_count_puts_the_steps_where_the_density_is(
    render_job: RenderJob, tmp_path: Path
) -> None:
    """With a step count the chord is cut to its occupied cells: the same count of steps over a
    shorter stretch, so a more exact image than plain stepping at that count, with fewer
    samples; a ray that meets only empty cells takes none and shows the background exactly."""
    images = [
        _blob_image("converged", False, 4096),
        _blob_image("plain", False, 24),
        _blob_image("skipping", True, 24),
    ]
    done = render_job(job_of(*images, textures=_blob_and_grid(tmp_path)))
    manifest = done.entries
    converged = done.pixels("converged")
    plain, skipping = done.pixels("plain"), done.pixels("skipping")
    plain_error = np.abs(plain - converged).max()
    skipping_error = np.abs(skipping - converged).max()
    assert plain_error > 1e-3, plain_error  # 24 steps over the whole box are visibly off
    assert skipping_error < 0.5 * plain_error, (skipping_error, plain_error)
    assert manifest["skipping"].samples < 0.5 * manifest["plain"].samples
    # Absorption mode over a white background: a ray through empty cells only is exactly 1.
    untouched = converged[..., 0] == 1.0
    assert untouched.mean() > 0.3
    assert np.all(skipping[untouched][:, :3] == 1.0) and np.all(skipping[untouched][:, 3] == 0)


def _skip_job(
    tmp_path: Path,
    volume: np.ndarray,
    camera: dict[str, Any],
    steps: int,
    size: int = 16,
    **render: Any,
) -> dict[str, Any]:
    """Two images of `volume` (z, y, x), plain and skipping over its baked max grid."""
    volume.astype(np.float32).tofile(tmp_path / "v.raw")
    grid = max_grid(volume)
    grid.astype(np.float32).tofile(tmp_path / "g.raw")
    images = []
    for name, skipping in (("plain", False), ("skipping", True)):
        image = texture_image(name, "v", [[-1, -1, -1], [1, 1, 1]])
        image.update(width=size, height=size, camera=camera)
        image["render"].update(steps=steps, **render)
        if "step_length" in render:
            image["shader"]["defines"]["VKVOL_STEP_BY_LENGTH"] = "1"
        if skipping:
            image["shader"]["defines"]["VKVOL_FEATURE_EMPTY_SPACE_SKIP"] = "1"
            image["volume"]["skip_grid"] = "g"
        images.append(image)
    textures = {
        "v": {"path": str(tmp_path / "v.raw"), "dims": list(volume.shape[::-1]), "type": "f32"},
        "g": {"path": str(tmp_path / "g.raw"), "dims": list(grid.shape[::-1]), "type": "f32"},
    }
    return job_of(*images, textures=textures)


def _plain_and_skipping(render_job: RenderJob, job: dict[str, Any]) -> tuple[Any, Any]:
    done = render_job(job)
    return done.pixels("plain"), done.pixels("skipping")


def test_skipping_keeps_the_density_of_rays_that_graze_a_face(
    render_job: RenderJob, tmp_path: Path
) -> None:
    # The near half of a cube of density, the far half empty; the middle row of the image runs
    # (an odd height: a row through the centre) along the box's top face, tilted down by about
    # a float's rounding of it: the walk from the far end starts on the face, and must not call
    # the whole chord empty.
    volume = np.ones((32, 32, 32), np.float32)
    volume[:16] = 0  # z < 0
    for dy in (0.0, 1.2e-7, 1e-6):
        camera = {"eye": [0.3, 1.0, 4.0], "target": [0.3, 1.0 - dy, -100.0], "fov_y_deg": 20}
        work = tmp_path / f"dy{dy:g}"
        work.mkdir()
        job = _skip_job(work, volume, camera, 64, size=9)
        plain, skipping = _plain_and_skipping(render_job, job)
        assert plain[:, :, 3].max() > 0.8  # the rays cross the density
        assert np.abs(plain - skipping).max() < 1e-3, dy


def test_skipping_maps_a_partial_last_block_by_voxels(
    render_job: RenderJob, tmp_path: Path
) -> None:
    # 12 voxels per axis: two cells of 8 and 4 voxels. One slab of density at x voxel 6 lies in
    # the first cell; a world-space split into equal halves would put it in the second, empty.
    volume = np.zeros((12, 12, 12), np.float32)
    volume[:, :, 6] = 1.0
    camera = {"eye": [-4.0, 0.05, 0.03], "target": [0.0, 0.05, 0.03], "fov_y_deg": 10}
    by_length = _skip_job(tmp_path, volume, camera, 1024, step_length=2.0 / 256)
    plain, skipping = _plain_and_skipping(render_job, by_length)
    assert plain[8, 8, 0] < 0.9  # the slab absorbs
    assert np.array_equal(plain, skipping)
    counted = tmp_path / "count"
    counted.mkdir()
    plain, skipping = _plain_and_skipping(render_job, _skip_job(counted, volume, camera, 256))
    assert np.abs(plain - skipping).max() < 1e-3


def test_a_skip_grid_that_does_not_fit_its_texture_is_refused(runner: Path, tmp_path: Path) -> None:
    job = _skip_job(tmp_path, np.ones((12, 12, 12), np.float32), {"eye": [0, 0, 4],
                    "target": [0, 0, 0], "fov_y_deg": 30}, 16)  # fmt: skip
    job["textures"]["g"]["dims"] = [1, 1, 8]
    np.zeros(8, np.float32).tofile(job["textures"]["g"]["path"])
    done = render_job_failing(job, tmp_path, runner=runner)
    assert_runner_error(
        done, 2, 'volume.skip_grid "g" has 1x1x8 cells, but the 12x12x12 texture needs'
    )


def test_skipping_renders_the_same_smoke_with_fewer_samples(render_scene: RenderScene) -> None:
    # With a step length the samples stay where they were (with a step count the chord is cut
    # to its occupied cells instead: the blob above).
    small = ["image.width=96", "image.height=96", 'render.step_mode="length"']
    small += ["render.step_length=0.02", "render.steps=512"]
    plain = render_scene(SMOKE, *small)
    skipping = render_scene(SMOKE, *small, "volume.empty_space_skipping=true")
    assert skipping.entry().samples < plain.entry().samples
    difference = abs(skipping.pixels() - plain.pixels()).max()
    assert difference == 0.0
