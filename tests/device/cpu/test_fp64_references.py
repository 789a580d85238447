"""The fp64 references (`vkvol.cpu`) against the device: the shader's volume functions ported to
fp64 (the same noise and time wrap, or the same voxels through the same trilinear filter) give
the device's image at equal steps to within the GPU's arithmetic, and renders converge to the
integrated reference as h^2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.images import write_exr
from support.paths import SCENES
from support.runner import RenderScene
from vkvol.cpu.assets import volume_assets
from vkvol.cpu.closed_form import closed_form_image
from vkvol.cpu.reference import integrated_reference, march_scene
from vkvol.metrics import compare
from vkvol.scene import load_scene

SMALL = ["image.width=40", "image.height=40", "volume.time=12.5"]


@pytest.mark.parametrize("name", ["fireball", "explosion", "flame"])
def test_the_shader_matches_the_fp64_port_at_equal_steps(
    render_scene: RenderScene, name: str
) -> None:
    """Same samples, fp32 on the device against fp64 on the CPU: noise (procedural, or the
    flame's texture through a trilinear filter), ramps and profiles, the integral."""
    steps = 96
    sets = ["image.width=40", "image.height=40", f"render.steps={steps}"]
    rendered = render_scene(SCENES / f"{name}.toml", *sets)
    scene = load_scene(SCENES / f"{name}.toml", sets)
    assets = volume_assets(scene, rendered.out_dir / "assets")
    cpu = march_scene(scene, steps, assets)
    assert cpu[..., 3].max() > 0.5
    assert np.max(np.abs(rendered.pixels() - cpu)) < 2e-5


def test_renders_converge_to_the_reference(render_scene: RenderScene) -> None:
    scene = load_scene(SCENES / "fireball.toml", SMALL)
    reference = integrated_reference(scene, tolerance=1e-3).image.astype(np.float32)
    errors = []
    for steps in (16, 64, 256):
        pixels = render_scene(SCENES / "fireball.toml", *SMALL, f"render.steps={steps}").pixels()
        errors.append(compare(reference, pixels, "hdr"))
    rmse = [e.rmse for e in errors]
    assert rmse[0] > 4 * rmse[1] > 16 * rmse[2] / 1.5  # about h^2: x16 per 4x the steps
    assert errors[2].flip < 0.01
    assert all(e.nan == 0 and e.inf == 0 for e in errors)


# A small texture volume whose axes all differ (dims 12 x 9 x 7 in bounds that are neither cubic
# nor centred), so that a swapped axis, a flipped one or an off-by-half-voxel convention shows.
TEXTURE_DIMS = (12, 9, 7)
# A transfer function: transparent at 0, kinks inside, HDR blue at the top.
TEXTURE_RAMP = (
    "[[0.0, 0.0, 0.0, 0.0, 0.0], [0.3, 1.0, 0.2, 0.1, 0.4], [0.7, 0.2, 1.0, 0.3, 0.8], "
    "[1.0, 0.3, 0.3, 2.0, 1.0]]"
)
TEXTURE_SCENE = """
[camera]
eye = [0.6, 0.5, 3.0]
target = [0.0, 0.0, 0.0]
fov_y_deg = 45.0

[image]
width = 64
height = 64

[volume]
kind = "texture"
file = "{file}"
dims = [12, 9, 7]
type = "{type}"
bounds = [[-1.0, -0.7, -0.5], [1.0, 0.8, 0.6]]
density = 2.0
{look}

[render]
steps = 96
"""


def _texture_scene(folder: Path, voxel_type: str, ramp: bool) -> Path:
    """Random voxels (fixed seed) in [0, 1] written as `voxel_type`, and a scene of them."""
    width, height, depth = TEXTURE_DIMS
    values = np.random.default_rng(7).random((depth, height, width))
    if voxel_type == "f32":
        values.astype("<f4").tofile(folder / "voxels.raw")
    else:
        top = 255 if voxel_type == "u8" else 65535
        np.round(values * top).astype("<u1" if voxel_type == "u8" else "<u2").tofile(
            folder / "voxels.raw"
        )
    look = f"ramp = {TEXTURE_RAMP}" if ramp else "color = [0.5, 1.5, 0.25]"
    path = folder / "texture.toml"
    path.write_text(TEXTURE_SCENE.format(file="voxels.raw", type=voxel_type, look=look))
    return path


# Filtered f32 and u16 voxels are exact in fp32; u8 ones are good to about one 8-bit step of the
# value (lavapipe, like GPUs whose filter weights have 8 fractional bits, interpolates 8-bit
# texels in fixed point), which through this ramp's steepest alpha slope (1.33) and the density
# moves a 96-sample ray's pixel by up to about 1e-2 (measured 3e-3, without bias).
EQUAL_STEPS_BOUND = {"f32": 2e-5, "u16": 2e-5, "u8": 1e-2}


@pytest.mark.parametrize(
    ("voxel_type", "ramp"), [("f32", True), ("u16", False), ("u8", True)], ids=str
)
def test_the_shader_matches_the_fp64_texture_volume_at_equal_steps(
    render_scene: RenderScene, tmp_path: Path, voxel_type: str, ramp: bool
) -> None:
    """The texture volume's fp64 port (voxels read as the runner reads them, voxel centres,
    clamp to edge, trilinear, the transfer function's LUT) against the shader at the same 96
    samples per ray: only the GPU's arithmetic differs (EQUAL_STEPS_BOUND; f32 and u16 measured
    about 1.5e-6)."""
    path = _texture_scene(tmp_path, voxel_type, ramp)
    rendered = render_scene(path)
    scene = load_scene(path)
    cpu = march_scene(scene, 96, volume_assets(scene))
    assert cpu[..., 3].max() > 0.5  # rays do cross the medium
    difference = rendered.pixels() - cpu
    assert np.max(np.abs(difference)) < EQUAL_STEPS_BOUND[voxel_type]
    assert np.sqrt(np.mean(difference**2)) < EQUAL_STEPS_BOUND[voxel_type] / 10


def test_texture_renders_converge_to_the_fp64_reference(
    render_scene: RenderScene, tmp_path: Path
) -> None:
    """The converged reference (tolerance 1e-4, so within about 3e-5 of the limit) against
    renders by length steps: the error falls as h^2 (x16 per 4x smaller step; measured RMSE
    8.4e-4, 5.3e-5, 3.2e-6), and at 1/800 of the box's width it is under 2e-4 everywhere."""
    path = _texture_scene(tmp_path, "f32", ramp=True)
    converged = integrated_reference(load_scene(path), tolerance=1e-4)
    assert converged.change <= 1e-4
    reference = converged.image.astype(np.float32)
    errors = []
    for step in (0.04, 0.01, 0.0025):
        sets = ['render.step_mode="length"', f"render.step_length={step}", "render.steps=4096"]
        errors.append(compare(reference, render_scene(path, *sets).pixels(), "hdr"))
    rmse = [e.rmse for e in errors]
    assert rmse[0] > 8 * rmse[1] > 64 * rmse[2]
    assert errors[2].max_abs < 2e-4
    assert errors[2].flip < 1e-3
    assert all(e.nan == 0 and e.inf == 0 for e in errors)


LIGHTING = """
[lighting]
direction = [1.0, 0.8, 0.25]
color = [1.0, 0.9, 0.7]
ambient = 0.15
albedo = 0.8
shadow_steps = {shadow_steps}
"""


def _lit(path: Path, shadow_steps: int, mode: str = "emission-absorption") -> Path:
    """The scene at `path` with a lit copy beside it: the sun towards +x, +y, a little +z."""
    text = path.read_text(encoding="utf-8")
    if "mode = " not in text:
        text = text.replace("[render]\n", f'[render]\nmode = "{mode}"\n')
    lit = path.with_name(f"lit-{shadow_steps}-{path.name}")
    lit.write_text(text + LIGHTING.format(shadow_steps=shadow_steps), encoding="utf-8")
    return lit


@pytest.mark.parametrize(("shadow_steps", "gradients"), [(0, False), (48, False), (48, True)])
def test_the_lit_shader_matches_the_fp64_port_at_equal_steps(
    render_scene: RenderScene, tmp_path: Path, shadow_steps: int, gradients: bool
) -> None:
    """Single scattering (ambient plus the directional light, shadow rays of `shadow_steps`
    midpoint samples, which the fp64 port takes at half the eye ray's 96; with `gradients`,
    Lambert's term of the baked gradients) against the shader at the same samples: f32 voxels
    through a ramp, so only the GPU's arithmetic differs."""
    path = _lit(_texture_scene(tmp_path, "f32", ramp=True), shadow_steps)
    if gradients:
        text = path.read_text(encoding="utf-8").replace(
            "density = 2.0\n", "density = 2.0\ngradients = true\n"
        )
        path.write_text(text, encoding="utf-8")
    rendered = render_scene(path)
    scene = load_scene(path)
    cpu = march_scene(scene, 96, volume_assets(scene))
    unlit_scene = load_scene(_texture_scene(tmp_path, "f32", ramp=True))
    unlit = march_scene(unlit_scene, 96, volume_assets(unlit_scene))
    # The light shows: the scattered term changes the image, the shadows more where they fall.
    assert np.max(np.abs(cpu - unlit)) > 0.1
    if gradients:  # and Lambert's term more again
        flat = load_scene(path, ["volume.gradients=false"])
        assert np.max(np.abs(cpu - march_scene(flat, 96, volume_assets(flat)))) > 0.05
    difference = rendered.pixels() - cpu
    assert np.max(np.abs(difference)) < 2e-5, np.max(np.abs(difference))


def test_lit_renders_converge_to_the_fp64_reference(
    render_scene: RenderScene, tmp_path: Path
) -> None:
    """Lit and shadowed: renders with more eye and shadow steps approach the fp64 reference (its
    shadow rays marched and refined with the eye rays) as h^2 (measured RMSE 9.6e-3, 6.8e-4,
    4.2e-5 at 8, 32, 128 steps; the reference at tolerance 1e-3 is within 7.6e-5 of one at
    1e-4)."""
    path = _lit(_texture_scene(tmp_path, "f32", ramp=True), shadow_steps=8)
    small = ["image.width=32", "image.height=32"]
    converged = integrated_reference(load_scene(path, small), tolerance=1e-3)
    assert converged.change <= 1e-3
    reference = converged.image.astype(np.float32)
    errors = []
    for steps in (8, 32, 128):
        quality = [f"render.steps={steps}", f"lighting.shadow_steps={steps // 2}"]
        errors.append(compare(reference, render_scene(path, *small, *quality).pixels(), "hdr"))
    rmse = [e.rmse for e in errors]
    assert rmse[0] > 8 * rmse[1] and rmse[1] > 8 * rmse[2], rmse
    assert errors[2].max_abs < 1e-3, errors[2]
    assert errors[2].flip < 1e-3, errors[2]


def test_the_fp64_port_has_the_shaders_geometry(render_scene: RenderScene, tmp_path: Path) -> None:
    """[geometry] at equal steps, device against fp64: the fireball cut by a tilted plane and an
    opaque box, and again by a depth image over a background image; box-cut-by-plane against its
    closed form. Only the GPU's arithmetic differs (measured: at most 1.1e-6)."""
    width, height = 48, 40
    small = [f"image.width={width}", f"image.height={height}", "render.steps=96"]
    cut = [*small, "geometry.planes=[[0.3, 1.0, 0.2, 0.25]]",
           "geometry.boxes=[[[-0.2, -0.3, 0.1], [0.35, 0.25, 0.6]]]"]  # fmt: skip
    # View depth of the plane z = 0.15 (the camera looks down -z from z = 3.5) on the left half.
    depth = np.zeros((height, width), np.float32)
    depth[:, : width // 2] = 3.5 - 0.15
    rng = np.random.default_rng(5)
    backdrop = rng.uniform(0.0, 1.0, (height, width, 4)).astype(np.float32)
    depth_path = write_exr(tmp_path / "depth.exr", {"Z": depth})
    backdrop_path = write_exr(tmp_path / "backdrop.exr", backdrop)
    imaged = [*small, f'geometry.depth_image="{depth_path}"',
              f'geometry.background_image="{backdrop_path}"']  # fmt: skip
    for sets in (cut, imaged):
        scene = load_scene(SCENES / "fireball.toml", sets)
        plain = march_scene(load_scene(SCENES / "fireball.toml", small), 96, volume_assets(scene))
        cpu = march_scene(scene, 96, volume_assets(scene))
        assert np.mean(np.abs(cpu - plain) > 0.02) > 0.1  # the geometry changes the image
        off = np.abs(render_scene(SCENES / "fireball.toml", *sets).pixels() - cpu)
        assert np.max(off) < 2e-5, np.max(off)
    box = SCENES / "box-cut-by-plane.toml"
    exact = closed_form_image(load_scene(box))
    rendered = render_scene(box).pixels()
    # Absorption: rgb is the transmittance times the background, to the analytic bound.
    assert np.max(np.abs(rendered[..., :3] - exact[..., :3]) / exact[..., :3]) < 1e-5
    assert np.max(np.abs(rendered[..., 3] - exact[..., 3])) < 1e-5


@pytest.mark.parametrize("name", ["homogeneous-box", "analytic/gaussian", "analytic/linear-ramp"])
def test_lit_closed_form_media_are_integrated_as_the_shader_has_them(
    render_scene: RenderScene, name: str
) -> None:
    """The media with a closed form unlit have none lit: their volume functions are ported, and
    the lit shader matches the fp64 port at equal steps (64 eye steps, 32 shadow steps, the
    port's half)."""
    sets = ["image.width=40", "image.height=32", "render.steps=64",
            'render.mode="emission-absorption"', "lighting.direction=[1.0, 0.8, 0.25]",
            "lighting.shadow_steps=32", "lighting.albedo=0.8", "lighting.ambient=0.1"]  # fmt: skip
    path = SCENES / f"{name}.toml"
    scene = load_scene(path, sets)
    cpu = march_scene(scene, 64, volume_assets(scene))
    unlit = load_scene(path, [*sets[:4]])
    assert np.max(np.abs(cpu - march_scene(unlit, 64, volume_assets(unlit)))) > 0.05
    difference = np.abs(render_scene(path, *sets).pixels() - cpu)
    assert np.max(difference) < 2e-5, np.max(difference)
