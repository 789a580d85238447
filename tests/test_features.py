"""End-to-end tests of the user volume kind: a GLSL volume function of the user's own.

The numeric tests of the marcher's features (stepping, jitter, early exit, lighting, classic
compositing) live with the runner's; these check the pipeline's side: that a user file is
compiled into the marcher, reads its parameters, and that its compile errors name it.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
from conftest import RenderScene
from support import DATA, SCENES, outputs_in, run_cli

SCENE = SCENES / "user-volume.toml"
EXIT_BAD_INPUT = 2
# Odd, so that the centre pixel's ray is the view axis through the sphere's centre.
SIZE = 65


def sphere_opacity(density: float, s: float, half_chord: float = 1.0) -> float:
    """1 - T on the axis through the sphere: optical depth density * integral of the Gaussian
    exp(-z^2 / (2 s^2)) over the box's chord [-half_chord, half_chord]."""
    depth = density * s * math.sqrt(2.0 * math.pi) * math.erf(half_chord / (s * math.sqrt(2.0)))
    return -math.expm1(-depth)


def test_user_volume_renders(render_scene: RenderScene) -> None:
    rendered = render_scene(SCENE, f"image.width={SIZE}", f"image.height={SIZE}")
    pixels = rendered.pixels()
    assert pixels.shape == (SIZE, SIZE, 4)
    assert np.all(np.isfinite(pixels)), "NaN or Inf in the image"
    rgb, alpha = pixels[..., :3], pixels[..., 3]
    assert alpha.min() >= 0.0 and alpha.max() <= 1.0, (alpha.min(), alpha.max())
    centre = alpha[SIZE // 2, SIZE // 2]
    for corner in [(0, 0), (0, -1), (-1, 0), (-1, -1)]:
        assert centre > alpha[corner], f"centre alpha {centre}, corner {corner} {alpha[corner]}"
        assert alpha[corner] < 0.05, f"the sphere is soft: corner {corner} alpha {alpha[corner]}"
    assert centre > 0.5, "the sphere's core is opaque-ish"
    # The emission is the scene's colour everywhere, so the premultiplied rgb is colour * alpha:
    # volume.color reaches the user function.
    with open(SCENE, "rb") as file:
        raw = tomllib.load(file)
    colour = np.array(raw["volume"]["color"], dtype=np.float64)
    np.testing.assert_allclose(rgb, alpha[..., None] * colour, rtol=1e-3, atol=1e-5)

    image = rendered.image()
    assert image["name"] == "user-volume"
    assert image["metadata"]["volume"]["kind"] == "user"
    assert image["metadata"]["volume"]["source"] == str(
        SCENES.resolve() / "user" / "soft_sphere.glsl"
    )


def test_user_params_reach_the_shader(render_scene: RenderScene) -> None:
    # params[0] is the sphere's standard deviation s: the centre pixel follows the closed form.
    size = [f"image.width={SIZE}", f"image.height={SIZE}"]
    density = 4.0
    opacities = []
    for s in (0.35, 0.2):
        rendered = render_scene(SCENE, *size, f"volume.density={density}", f"volume.params=[{s}]")
        centre = float(rendered.pixels()[SIZE // 2, SIZE // 2, 3])
        expected = sphere_opacity(density, s)
        # Compared as optical depth, -log(1 - alpha), which is linear in s.
        assert math.isclose(-math.log1p(-centre), -math.log1p(-expected), rel_tol=1e-3), (
            f"s = {s}: centre alpha {centre}, expected {expected}"
        )
        opacities.append(centre)
    assert opacities[0] > opacities[1], "a wider sphere is more opaque"


def test_user_volume_compile_error_names_its_file_and_line(runner: Path, tmp_path: Path) -> None:
    source = DATA / "user_volume_error.glsl"
    lines = source.read_text().splitlines()
    (line,) = [n for n, text in enumerate(lines, start=1) if "ERROR HERE" in text]
    assert line == 4
    text = SCENE.read_text()
    old = 'source = "user/soft_sphere.glsl"'
    assert old in text
    scene = tmp_path / "broken-user.toml"
    scene.write_text(text.replace(old, f"source = {json.dumps(str(source.resolve()))}"))
    out = tmp_path / "out"
    completed = run_cli("render", scene, "--out", out, "--validation", runner=runner)
    assert completed.returncode == EXIT_BAD_INPUT, completed.describe()
    assert f"user_volume_error.glsl:{line}" in completed.stderr, completed.describe()
    assert "vkvol-runner: error:" in completed.stderr, completed.describe()
    assert outputs_in(out) == [], f"a failed render left {outputs_in(out)}"
