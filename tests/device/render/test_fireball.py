"""The procedural fireball rendered end to end through `vkvol render`: plausible pixels (clear
corners, an opaque glowing core, red over blue, round), the outputs where the manifest says, the
manifest's entry and device, the EXR header's hash and metadata, and the paths printed."""

from __future__ import annotations

import json

from support.images import assert_plausible, png_size, read_exr_header
from support.paths import SCENES
from support.runner import RenderScene
from vkvol.scene import load_scene

SCENE = SCENES / "fireball.toml"
# A quarter of the scene's size, so that lavapipe (on the CPU) renders it in well under a second.
SIZE = 128


def test_fireball(render_scene: RenderScene) -> None:
    rendered = render_scene(SCENE, f"image.width={SIZE}", f"image.height={SIZE}")
    pixels = rendered.pixels()
    # The ramp's brightest stop bounds the emission per unit opacity.
    brightest = max(max(stop[1:4]) for stop in load_scene(SCENE).volume.gradient)
    assert_plausible(pixels, shape=(SIZE, SIZE), emission_max=brightest)
    rgb, alpha = pixels[..., :3], pixels[..., 3]

    for corner in [(0, 0), (0, -1), (-1, 0), (-1, -1)]:
        assert alpha[corner] < 1e-3, f"corner {corner} alpha {alpha[corner]}"
        assert rgb[corner].max() < 1e-3, f"corner {corner} rgb {rgb[corner]}"

    centre = pixels[SIZE // 2 - 2 : SIZE // 2 + 2, SIZE // 2 - 2 : SIZE // 2 + 2]
    assert centre[..., 3].min() > 0.8, "the core is opaque-ish"
    assert centre[..., :3].mean() > 0.5, "the core glows"
    assert centre[..., 0].mean() >= centre[..., 2].mean(), "fire is red-yellow, not blue"
    # The flame is round-ish and fades out: a ring well inside the corners is thinner.
    assert alpha[SIZE // 2, 4] < centre[..., 3].mean()

    entry = rendered.entry()
    assert entry.name == "fireball"
    assert (entry.width, entry.height) == (SIZE, SIZE)
    assert entry.gpu_ms > 0
    assert entry.samples > 0
    assert entry.shader_hash
    assert entry.metadata["image"]["width"] == SIZE
    device = rendered.manifest.device
    assert device.name and device.driver_name == "llvmpipe"

    assert rendered.path("exr") == rendered.out_dir / "fireball.exr"
    assert rendered.path("png") == rendered.out_dir / "fireball.png"
    assert png_size(rendered.path("png")) == (SIZE, SIZE)

    header = read_exr_header(rendered.path("exr"))
    assert header["vkvol:shader_hash"] == entry.shader_hash
    metadata = json.loads(header["vkvol:metadata"])
    assert metadata["volume"]["kind"] == "fireball"
    assert metadata["image"] == {"width": SIZE, "height": SIZE}
    assert metadata["render"]["steps"] == 128
    assert metadata == entry.metadata, "the header holds the manifest's metadata"

    assert str(rendered.out_dir / "fireball.exr") in rendered.completed.stdout
    assert str(rendered.out_dir / "fireball.png") in rendered.completed.stdout
