"""Gradient lighting of a texture volume (`VKVOL_FEATURE_GRADIENTS`): baked gradients shade by
Lambert's law (a normal facing the light is unshaded, one facing away gets no direct light) and
change the light, never the opacity; the smoke scene with its baked gradients too."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from support.jobs import job_of, texture_image
from support.paths import SCENES
from support.runner import RenderJob, RenderScene

SMOKE = SCENES / "smoke-texture.toml"


def test_baked_gradients_shade_by_lamberts_law(render_job: RenderJob, tmp_path: Path) -> None:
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
    done = render_job(job_of(*images, textures=textures))
    facing, behind, unshaded = (done.pixels(k) for k in ("facing", "behind", "unshaded"))
    assert facing[..., 0].max() > 0.1
    assert np.array_equal(facing, unshaded)  # the normal faces the light: cos = 1
    assert np.all(behind[..., :3] == 0.0)  # facing away: no direct light, no ambient
    assert np.array_equal(behind[..., 3], facing[..., 3])  # shading changes light, not opacity


def test_gradient_lighting_renders(render_scene: RenderScene) -> None:
    small = ["image.width=96", "image.height=96"]
    shaded = render_scene(SMOKE, *small, "volume.gradients=true").pixels()
    plain = render_scene(SMOKE, *small).pixels()
    assert abs(shaded[..., 3] - plain[..., 3]).max() == 0.0  # light changes, opacity does not
    assert shaded[..., :3].sum() < plain[..., :3].sum()  # Lambert's cosine only ever darkens
