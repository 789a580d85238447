"""Static 3D textures: an OpenVDB fog sphere written by OpenVDB's own Python bindings renders in
absorption mode within 1e-3 of the sphere's analytic chord-length transmittance; raw files load
with their dimensions, and bad volume files are named."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tifffile
from support import REPO_ROOT, read_exr
from vkvol.bake import max_grid

SHADERS = REPO_ROOT / "shaders"
SYSTEM_PYTHON = "/usr/bin/python3"  # python3-openvdb imports under Debian's Python only
WIDTH = HEIGHT = 96
EYE = np.array([0.4, 0.9, 3.2])
FOV_Y_DEG = 45.0
RADIUS = 0.8
DENSITY = 1.7


def texture_image(name: str, texture: str, bounds: list[list[float]]) -> dict[str, Any]:
    return {
        "name": name,
        "shader": {
            "source": str(SHADERS / "techniques" / "march.comp.glsl"),
            "include_dirs": [str(SHADERS / "include"), str(SHADERS)],
            "defines": {"VKVOL_VOLUME_KIND": "4"},
        },
        "width": WIDTH,
        "height": HEIGHT,
        "camera": {"eye": EYE.tolist(), "target": [0, 0, 0], "fov_y_deg": FOV_Y_DEG},
        "volume": {
            "bounds_min": bounds[0],
            "bounds_max": bounds[1],
            "density": DENSITY,
            "texture": texture,
        },
        "render": {"steps": 512, "mode": "absorption"},
    }


def run_runner(runner: Path, *args: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(runner), *map(str, args)], capture_output=True, text=True, timeout=240
    )


def render_job(runner: Path, tmp_path: Path, job: dict[str, Any]) -> Path:
    (tmp_path / "job.json").write_text(json.dumps(job))
    out = tmp_path / "out"
    done = run_runner(runner, "render", tmp_path / "job.json", "--out", out, "--validation")
    assert done.returncode == 0, done.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["validation"]["messages"] == 0
    return out


def sphere_reference() -> tuple[np.ndarray, np.ndarray]:
    """fp64 transmittance through the sharp sphere, and each ray's closest approach to 0."""
    forward = -EYE / np.linalg.norm(EYE)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_half = np.tan(np.radians(FOV_Y_DEG) / 2)
    i, j = np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT))
    u, v = (i + 0.5) / WIDTH, (j + 0.5) / HEIGHT
    d = (
        forward
        + ((2 * u - 1) * tan_half)[..., None] * right
        + ((1 - 2 * v) * tan_half)[..., None] * up
    )
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    along = -(d @ EYE)
    closest = np.sqrt(np.maximum(EYE @ EYE - along**2, 0.0))
    chord = 2 * np.sqrt(np.maximum(RADIUS**2 - closest**2, 0.0))
    return np.exp(-DENSITY * chord), closest


def test_openvdb_fog_sphere_matches_the_analytic_chord(runner: Path, tmp_path: Path) -> None:
    n = 128
    vdb = tmp_path / "sphere.vdb"
    writer = REPO_ROOT / "tests" / "tools" / "write_fog_sphere_vdb.py"
    subprocess.run([SYSTEM_PYTHON, str(writer), str(vdb), str(n), str(RADIUS)], check=True)
    info = run_runner(runner, "volume-info", vdb)
    assert info.returncode == 0, info.stderr
    described = json.loads(info.stdout)
    assert described["description"] == "openvdb grid density"
    bounds = described["world_bounds"]
    # The data window is aligned to OpenVDB's leaf nodes: it covers the sphere, in whole voxels.
    size = np.subtract(bounds[1], bounds[0])
    assert np.allclose(size / described["dims"], 2.0 / n)
    assert np.all(np.array(bounds[0]) < -RADIUS) and np.all(np.array(bounds[1]) > RADIUS)
    job = {
        "version": 2,
        "textures": {"sphere": {"path": str(vdb)}},
        "images": [texture_image("sphere", "sphere", bounds)],
    }
    out = render_job(runner, tmp_path, job)
    got = read_exr(out / "sphere.exr")[..., 0]
    expected, closest = sphere_reference()
    # Allowing for the voxelisation: the surface is a two-voxel smooth ramp sampled on the grid,
    # so chords near the silhouette, which run a long way through the ramp, differ from the
    # sharp sphere's. Measured on lavapipe: 7.5e-3 within 2 voxels of the silhouette, 1.4e-3 at
    # 6 voxels, 7.5e-4 beyond 9.6 voxels (0.15), 2.5e-4 beyond 19 voxels.
    away = np.abs(closest - RADIUS) > 0.15
    inside = closest < RADIUS - 0.15
    assert inside.sum() > 1000
    error = np.abs(got - expected)[away]
    assert error.max() < 1e-3, error.max()


BOX = [[-0.9, -0.8, -0.7], [0.9, 0.8, 0.7]]


def box_transmittance() -> np.ndarray:
    """fp64 exp(-density * chord) through BOX from the test camera."""
    lo, hi = np.array(BOX[0]), np.array(BOX[1])
    forward = -EYE / np.linalg.norm(EYE)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    t = np.tan(np.radians(FOV_Y_DEG) / 2)
    i, j = np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT))
    d = forward + ((2 * (i + 0.5) / WIDTH - 1) * t)[..., None] * right
    d = d + ((1 - 2 * (j + 0.5) / HEIGHT) * t)[..., None] * up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    with np.errstate(divide="ignore"):
        t0, t1 = (lo - EYE) / d, (hi - EYE) / d
    t_near = np.maximum(np.minimum(t0, t1).max(-1), 0.0)
    chord = np.maximum(np.maximum(t0, t1).min(-1) - t_near, 0.0)
    return np.exp(-DENSITY * chord)


def render_constant(runner: Path, tmp_path: Path, texture: dict[str, Any]) -> None:
    """A constant full-scale volume in a box is the homogeneous box: T = exp(-density * chord)."""
    job = {"version": 2, "textures": {"c": texture}, "images": [texture_image("c", "c", BOX)]}
    got = read_exr(render_job(runner, tmp_path, job) / "c.exr")[..., 0]
    expected = box_transmittance()
    assert (expected < 0.5).sum() > 100
    assert np.max(np.abs(got - expected) / expected) < 1e-5


@pytest.mark.parametrize("voxel_type,dtype", [("u8", np.uint8), ("u16", np.uint16), ("f32", "<f4")])
def test_raw_volumes_load_with_their_dimensions(
    runner: Path, tmp_path: Path, voxel_type: str, dtype: Any
) -> None:
    dims = (5, 4, 3)
    full = 1.0 if voxel_type == "f32" else np.iinfo(dtype).max
    raw = tmp_path / "constant.raw"
    np.full(dims[::-1], full, dtype=dtype).tofile(raw)  # x fastest
    render_constant(runner, tmp_path, {"path": str(raw), "dims": list(dims), "type": voxel_type})


def test_tiff_stacks_load_as_volumes(runner: Path, tmp_path: Path) -> None:
    stack = tmp_path / "constant.tif"
    tifffile.imwrite(stack, np.ones((3, 4, 5), dtype=np.float32), photometric="minisblack")
    info = run_runner(runner, "volume-info", stack)
    assert info.returncode == 0, info.stderr
    assert json.loads(info.stdout)["dims"] == [5, 4, 3]
    render_constant(runner, tmp_path, {"path": str(stack)})


def test_bad_volume_files_are_named(runner: Path, tmp_path: Path) -> None:
    raw = tmp_path / "short.raw"
    raw.write_bytes(b"\0" * 10)
    bad_size = run_runner(runner, "volume-info", raw, "--dims", 2, 2, 2, "--type", "u16")
    assert bad_size.returncode == 2
    assert "short.raw: is 10 bytes, but 2x2x2 voxels of 2 bytes need 16" in bad_size.stderr
    no_dims = run_runner(runner, "volume-info", raw)
    assert no_dims.returncode == 2
    assert "textures.volume.dims: missing" in no_dims.stderr
    flat = tmp_path / "flat.tif"
    tifffile.imwrite(flat, np.ones((4, 4), dtype=np.float32))
    not_3d = run_runner(runner, "volume-info", flat)
    assert not_3d.returncode == 2
    assert "flat.tif: is a 2D image, not a volume" in not_3d.stderr
    text = tmp_path / "notes.txt"
    text.write_text("not a volume")
    wrong_kind = run_runner(runner, "volume-info", text)
    assert wrong_kind.returncode == 2
    assert "expected a .raw, .vdb, .tif or .tiff file, got notes.txt" in wrong_kind.stderr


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
    runner: Path, tmp_path: Path
) -> None:
    images = [_blob_image("plain", False, 1024, True), _blob_image("skipping", True, 1024, True)]
    job = {"version": 2, "textures": _blob_and_grid(tmp_path), "images": images}
    out = render_job(runner, tmp_path, job)
    manifest = {e["name"]: e for e in json.loads((out / "manifest.json").read_text())["images"]}
    with_skip = read_exr(out / "skipping.exr")
    without = read_exr(out / "plain.exr")
    assert (without[..., 0] < 0.9).sum() > 100  # the blob is visible
    assert np.array_equal(with_skip, without)  # the same sample positions, the empty ones left out
    assert manifest["skipping"]["samples"] < 0.5 * manifest["plain"]["samples"]


def test_empty_space_skipping_with_a_step_count_puts_the_steps_where_the_density_is(
    runner: Path, tmp_path: Path
) -> None:
    """With a step count the chord is cut to its occupied cells: the same count of steps over a
    shorter stretch, so a more exact image than plain stepping at that count, with fewer
    samples; a ray that meets only empty cells takes none and shows the background exactly."""
    images = [
        _blob_image("converged", False, 4096),
        _blob_image("plain", False, 24),
        _blob_image("skipping", True, 24),
    ]
    job = {"version": 2, "textures": _blob_and_grid(tmp_path), "images": images}
    out = render_job(runner, tmp_path, job)
    manifest = {e["name"]: e for e in json.loads((out / "manifest.json").read_text())["images"]}
    converged = read_exr(out / "converged.exr")
    plain, skipping = read_exr(out / "plain.exr"), read_exr(out / "skipping.exr")
    plain_error = np.abs(plain - converged).max()
    skipping_error = np.abs(skipping - converged).max()
    assert plain_error > 1e-3, plain_error  # 24 steps over the whole box are visibly off
    assert skipping_error < 0.5 * plain_error, (skipping_error, plain_error)
    assert manifest["skipping"]["samples"] < 0.5 * manifest["plain"]["samples"]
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
    return {"version": 2, "textures": textures, "images": images}


def _plain_and_skipping(runner: Path, tmp_path: Path, job: dict[str, Any]) -> tuple[Any, Any]:
    out = render_job(runner, tmp_path, job)
    return read_exr(out / "plain.exr"), read_exr(out / "skipping.exr")


def test_skipping_keeps_the_density_of_rays_that_graze_a_face(runner: Path, tmp_path: Path) -> None:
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
        plain, skipping = _plain_and_skipping(runner, work, job)
        assert plain[:, :, 3].max() > 0.8  # the rays cross the density
        assert np.abs(plain - skipping).max() < 1e-3, dy


def test_skipping_maps_a_partial_last_block_by_voxels(runner: Path, tmp_path: Path) -> None:
    # 12 voxels per axis: two cells of 8 and 4 voxels. One slab of density at x voxel 6 lies in
    # the first cell; a world-space split into equal halves would put it in the second, empty.
    volume = np.zeros((12, 12, 12), np.float32)
    volume[:, :, 6] = 1.0
    camera = {"eye": [-4.0, 0.05, 0.03], "target": [0.0, 0.05, 0.03], "fov_y_deg": 10}
    by_length = _skip_job(tmp_path, volume, camera, 1024, step_length=2.0 / 256)
    plain, skipping = _plain_and_skipping(runner, tmp_path, by_length)
    assert plain[8, 8, 0] < 0.9  # the slab absorbs
    assert np.array_equal(plain, skipping)
    counted = tmp_path / "count"
    counted.mkdir()
    plain, skipping = _plain_and_skipping(runner, counted, _skip_job(counted, volume, camera, 256))
    assert np.abs(plain - skipping).max() < 1e-3


def test_a_skip_grid_that_does_not_fit_its_texture_is_refused(runner: Path, tmp_path: Path) -> None:
    job = _skip_job(tmp_path, np.ones((12, 12, 12), np.float32), {"eye": [0, 0, 4],
                    "target": [0, 0, 0], "fov_y_deg": 30}, 16)  # fmt: skip
    job["textures"]["g"]["dims"] = [1, 1, 8]
    np.zeros(8, np.float32).tofile(job["textures"]["g"]["path"])
    (tmp_path / "job.json").write_text(json.dumps(job))
    done = run_runner(runner, "render", tmp_path / "job.json", "--out", tmp_path / "out")
    assert done.returncode == 2, done.stderr
    assert 'volume.skip_grid "g" has 1x1x8 cells, but the 12x12x12 texture needs' in done.stderr
    assert not (tmp_path / "out" / "skipping.exr").exists()


def test_baked_gradients_shade_by_lamberts_law(runner: Path, tmp_path: Path) -> None:
    # Density rising along +x: its gradient points to +x, so the normal -gradient faces -x.
    n = 16
    ramp = np.broadcast_to(((np.arange(n) + 0.5) / n).astype(np.float32), (n, n, n)).copy()
    ramp.tofile(tmp_path / "ramp.raw")
    gradient = np.zeros((n, n, n, 3), dtype=np.float32)
    gradient[..., 0] = 0.5  # d(density)/dx in world units over a box 2 wide
    gradient.tofile(tmp_path / "gradient.raw")
    textures = {
        "ramp": {"path": str(tmp_path / "ramp.raw"), "dims": [n] * 3, "type": "f32"},
        "gradient": {
            "path": str(tmp_path / "gradient.raw"),
            "dims": [n] * 3,
            "type": "f32",
            "channels": 3,
        },
    }
    images = []
    for name, towards_light, gradients in (
        ("facing", [-1.0, 0.0, 0.0], True),
        ("behind", [1.0, 0.0, 0.0], True),
        ("unshaded", [-1.0, 0.0, 0.0], False),
    ):
        spec = texture_image(name, "ramp", [[-1, -1, -1], [1, 1, 1]])
        spec["render"] = {"steps": 64, "mode": "emission-absorption"}
        spec["volume"]["color"] = [0.0, 0.0, 0.0]
        spec["lighting"] = {"direction": towards_light, "ambient": 0.0, "albedo": 1.0}
        spec["shader"]["defines"]["VKVOL_FEATURE_LIGHTING"] = "1"
        if gradients:
            spec["shader"]["defines"]["VKVOL_FEATURE_GRADIENTS"] = "1"
            spec["volume"]["gradients"] = "gradient"
        images.append(spec)
    out = render_job(runner, tmp_path, {"version": 2, "textures": textures, "images": images})
    facing, behind, unshaded = (
        read_exr(out / f"{k}.exr") for k in ("facing", "behind", "unshaded")
    )
    assert facing[..., 0].max() > 0.1
    assert np.array_equal(facing, unshaded)  # the normal faces the light: cos = 1
    assert np.all(behind[..., :3] == 0.0)  # facing away: no direct light, no ambient
    assert np.array_equal(behind[..., 3], facing[..., 3])  # shading changes light, not opacity
