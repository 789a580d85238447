"""The user volume kind rendered: a GLSL volume function of the user's own (scenes/user/
soft_sphere.glsl, a soft Gaussian sphere) compiled into the marcher, reading its colour and its
parameters (`volume.params`, `frame.user_params`) as the closed form of the sphere says."""

from __future__ import annotations

import math
import tomllib

import numpy as np
from support.images import assert_plausible
from support.paths import SCENES
from support.runner import RenderScene

SCENE = SCENES / "user-volume.toml"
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
    with open(SCENE, "rb") as file:
        raw = tomllib.load(file)
    colour = np.array(raw["volume"]["color"], dtype=np.float64)
    assert_plausible(pixels, shape=(SIZE, SIZE), emission_max=float(colour.max()))
    rgb, alpha = pixels[..., :3], pixels[..., 3]
    centre = alpha[SIZE // 2, SIZE // 2]
    for corner in [(0, 0), (0, -1), (-1, 0), (-1, -1)]:
        assert centre > alpha[corner], f"centre alpha {centre}, corner {corner} {alpha[corner]}"
        assert alpha[corner] < 0.05, f"the sphere is soft: corner {corner} alpha {alpha[corner]}"
    assert centre > 0.5, "the sphere's core is opaque-ish"
    # The emission is the scene's colour everywhere, so the premultiplied rgb is colour * alpha:
    # volume.color reaches the user function.
    np.testing.assert_allclose(rgb, alpha[..., None] * colour, rtol=1e-3, atol=1e-5)

    entry = rendered.entry()
    assert entry.name == "user-volume"
    assert entry.metadata["volume"]["kind"] == "user"
    assert entry.metadata["volume"]["source"] == str(SCENES.resolve() / "user" / "soft_sphere.glsl")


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
