"""The fp64 CPU integrator for the procedural fireball (pipeline/vkvol/reference.py): the
shader's volume function ported, with the same noise and time wrap, integrated in fp64 until a
doubling of the steps changes no pixel by more than the tolerance."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import RenderScene
from support import SCENES, read_exr, run_cli
from vkvol.metrics import compare
from vkvol.reference import _Assets, _flame_assets, _march_fp64, procedural_reference
from vkvol.scene import load_scene

SMALL = ["image.width=40", "image.height=40", "volume.time=12.5"]


def test_the_fp64_integrator_converges_to_its_tolerance() -> None:
    scene = load_scene(SCENES / "fireball.toml", SMALL)
    converged = procedural_reference(scene, tolerance=1e-3)
    assert converged.change <= 1e-3
    assert converged.image[..., 3].max() > 0.9  # a real fireball, not an empty box
    assert np.isfinite(converged.image).all()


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
    assets = _flame_assets(scene, rendered.out_dir / "assets") if name == "flame" else _Assets()
    cpu = _march_fp64(scene, steps, assets)
    assert cpu[..., 3].max() > 0.5
    assert np.max(np.abs(rendered.pixels() - cpu)) < 2e-5


def test_renders_converge_to_the_reference(render_scene: RenderScene) -> None:
    scene = load_scene(SCENES / "fireball.toml", SMALL)
    reference = procedural_reference(scene, tolerance=1e-3).image.astype(np.float32)
    errors = []
    for steps in (16, 64, 256):
        pixels = render_scene(SCENES / "fireball.toml", *SMALL, f"render.steps={steps}").pixels()
        errors.append(compare(reference, pixels, "hdr"))
    rmse = [e.rmse for e in errors]
    assert rmse[0] > 4 * rmse[1] > 16 * rmse[2] / 1.5  # about h^2: x16 per 4x the steps
    assert errors[2].flip < 0.01
    assert all(e.nan == 0 and e.inf == 0 for e in errors)


def test_vkvol_reference_integrates_the_fireball(runner: Path, tmp_path: Path) -> None:
    sets = [arg for value in SMALL for arg in ("--set", value)]
    done = run_cli("reference", SCENES / "fireball.toml", "--out", tmp_path, *sets, runner=runner)
    assert done.returncode == 0, done.describe()
    assert "fp64 integration" in done.stdout and "tolerance 0.001" in done.stdout
    assert read_exr(tmp_path / "fireball.exr").shape == (40, 40, 4)
