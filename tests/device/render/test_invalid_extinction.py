"""NaN, infinite and negative extinction are treated the same everywhere: as no medium, in the
eye march, the shadow march and the slices, and counted in the manifest; pixels that are not
finite are counted for every image, and the CLI warns (an error under --strict)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.images import read_exr
from support.paths import SCENES
from support.runner import run_cli

# Extinction poisoned in two slabs of the box: negative at x > 0.5, NaN at x < -0.5 (sqrt of a
# negative number); CLEAN is the same volume with those slabs empty.
POISONED = """\
VolumeSample vkvol_volume(vec3 position) {
  vec3 offset = position - 0.5 * (pc.bounds_min + pc.bounds_max);
  float e = pc.density * exp(-dot(offset, offset) / (2.0 * 0.35 * 0.35));
  if (position.x > 0.5) e = -5.0;
  if (position.x < -0.5) e = sqrt(-1.0 - position.y * position.y);
  return VolumeSample(e, pc.color);
}
"""
CLEAN = POISONED.replace("e = -5.0;", "e = 0.0;").replace(
    "e = sqrt(-1.0 - position.y * position.y);", "e = 0.0;"
)
# A finite medium whose emission is NaN: the pixels through it are not finite.
NAN_EMISSION = """\
VolumeSample vkvol_volume(vec3 position) {
  return VolumeSample(pc.density, vec3(sqrt(position.x - 10.0)));
}
"""


def scene_of(folder: Path, name: str, source: str, technique: str = "compute") -> Path:
    (folder / f"{name}.glsl").write_text(source, encoding="utf-8")
    text = (SCENES / "user-volume.toml").read_text(encoding="utf-8")
    text = text.replace('source = "user/soft_sphere.glsl"', f'source = "{folder / name}.glsl"')
    text = text.replace("width = 256", "width = 24").replace("height = 256", "height = 24")
    text = text.replace("steps = 128", f'steps = 64\ntechnique = "{technique}"')
    text += "\n[lighting]\ndirection = [0.0, 1.0, 0.0]\nshadow_steps = 16\n"
    scene = folder / f"{name}.toml"
    scene.write_text(text, encoding="utf-8")
    return scene


def render(runner: Path, scene: Path, out: Path, *flags: str) -> tuple[int, str, dict[str, Any]]:
    """`vkvol render SCENE --validation FLAGS`: its exit code, stderr, manifest and pixels."""
    done = run_cli("render", scene, "--out", out, "--validation", *flags, runner=runner)
    manifest = json.loads((out / "manifest.json").read_text()) if done.returncode in (0, 7) else {}
    pixels = read_exr(out / f"{scene.stem}.exr") if manifest else None
    return done.returncode, done.stderr, {"manifest": manifest, "pixels": pixels}


@pytest.mark.parametrize("technique", ["compute", "fragment", "slices"])
def test_poisoned_extinction_renders_as_no_medium_everywhere(
    runner: Path, tmp_path: Path, technique: str
) -> None:
    """The lit, shadowed render of the poisoned volume is the clean volume's, bit for bit:
    before, the shadow march summed the NaN (7,800 NaN values in the EXR) and the negative
    values (light amplified 7.6 against 1.5)."""
    code, stderr, poisoned = render(
        runner, scene_of(tmp_path, "poisoned", POISONED, technique), tmp_path / "p"
    )
    assert code == 0, stderr
    code, clean_err, clean = render(
        runner, scene_of(tmp_path, "clean", CLEAN, technique), tmp_path / "c"
    )
    assert code == 0, clean_err
    assert np.isfinite(poisoned["pixels"]).all()
    np.testing.assert_array_equal(poisoned["pixels"], clean["pixels"])
    (entry,) = poisoned["manifest"]["images"]
    assert entry["invalid_samples"] > 0 and entry["nonfinite_pixels"] == 0
    assert f"vkvol: warning: poisoned: {entry['invalid_samples']} sample(s) with NaN" in stderr
    (clean_entry,) = clean["manifest"]["images"]
    assert (clean_entry["invalid_samples"], clean_entry["nonfinite_pixels"]) == (0, 0)
    assert "warning" not in clean_err


def test_pixels_that_are_not_finite_are_counted_and_fail_under_strict(
    runner: Path, tmp_path: Path
) -> None:
    scene = scene_of(tmp_path, "nan", NAN_EMISSION)
    code, stderr, result = render(runner, scene, tmp_path / "warn")
    assert code == 0, stderr
    (entry,) = result["manifest"]["images"]
    hit = int((~np.isfinite(result["pixels"])).any(axis=2).sum())
    assert hit > 0 and entry["nonfinite_pixels"] == hit
    assert f"vkvol: warning: nan: {hit} pixel(s) NaN or infinite" in stderr
    code, stderr, _ = render(runner, scene, tmp_path / "strict", "--strict")
    assert code == 7, stderr
    assert f"vkvol: error: nan: {hit} pixel(s) NaN or infinite" in stderr
