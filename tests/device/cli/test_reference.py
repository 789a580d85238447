"""`vkvol reference` end to end: the closed form of an analytic scene (the oracle's, to fp32),
the fp64 integration of the fireball and of a texture lit through its gradients, and a scene it
has no reference for (a user's GLSL function) refused, saying why, with nothing written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from support.images import read_exr
from support.oracle import analytic_optical_depth, scene_rays
from support.paths import SCENES
from support.runner import run_cli
from vkvol.cpu.closed_form import closed_form_image
from vkvol.scene import load_scene

ANALYTIC = SCENES / "analytic"
SMALL = ["--set", "image.width=40", "--set", "image.height=40", "--set", "volume.time=12.5"]


def test_vkvol_reference_writes_the_closed_form(runner: Path, tmp_path: Path) -> None:
    done = run_cli("reference", ANALYTIC / "sphere.toml", "--out", tmp_path, runner=runner)
    assert done.returncode == 0, done.describe()
    written = read_exr(tmp_path / "sphere.exr")
    scene = load_scene(ANALYTIC / "sphere.toml")
    assert np.array_equal(written, closed_form_image(scene))
    # ... which is the oracle's: T x background in absorption mode, alpha 1 - T.
    eye, directions = scene_rays(scene)
    volume = scene.volume
    tau = analytic_optical_depth(
        volume.shape, volume.density, volume.width, eye, directions, *volume.bounds
    )
    background = np.array(scene.render.background[:3])
    np.testing.assert_allclose(written[..., :3], np.exp(-tau)[..., None] * background, atol=1e-6)
    np.testing.assert_allclose(written[..., 3], -np.expm1(-tau), atol=1e-6)
    not_analytic = run_cli(
        "reference", SCENES / "user-volume.toml", "--out", tmp_path / "user", runner=runner
    )
    assert not_analytic.returncode == 2, not_analytic.describe()
    assert "volume.kind = 'user': the fp64 integrator ports" in not_analytic.stderr
    assert not (tmp_path / "user" / "user-volume.exr").exists()


def test_vkvol_reference_integrates_the_fireball(runner: Path, tmp_path: Path) -> None:
    done = run_cli("reference", SCENES / "fireball.toml", "--out", tmp_path, *SMALL, runner=runner)
    assert done.returncode == 0, done.describe()
    assert "fp64 integration" in done.stdout and "tolerance 0.001" in done.stdout
    image = read_exr(tmp_path / "fireball.exr")
    assert image.shape == (40, 40, 4) and image[..., 3].max() > 0.9


def test_a_texture_lit_through_its_gradients_is_integrated(runner: Path, tmp_path: Path) -> None:
    """The smoke lit through its baked gradients has an fp64 reference (the Lambert term is
    ported; its match with the shader is tested in tests/device/cpu)."""
    done = run_cli(
        "reference", SCENES / "smoke-texture.toml", "--out", tmp_path,
        "--set", "volume.gradients=true", "--set", "image.width=16", "--set", "image.height=16",
        runner=runner,
    )  # fmt: skip
    assert done.returncode == 0, done.describe()
    assert "fp64 integration" in done.stdout
    assert read_exr(tmp_path / "smoke-texture.exr").shape == (16, 16, 4)


def test_an_out_folder_that_cannot_be_made_is_one_line_before_any_work(
    runner: Path, tmp_path: Path
) -> None:
    # Tests run as root, for whom no folder is read-only: a regular file where a folder goes.
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    for out in (blocker / "out", blocker):
        done = run_cli("reference", SCENES / "fireball.toml", "--out", out, *SMALL, runner=runner)
        assert done.returncode == 1, done.describe()
        assert done.stderr == (
            f"vkvol: error: cannot write into {out}: {blocker} is a file, not a folder\n"
        )
        assert done.stdout == "" and blocker.read_text() == "not a folder"
