"""The runner: device choice, the validation-layer gate, and set-up as a non-root user."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from support import REPO_ROOT

SHADERS = REPO_ROOT / "shaders"


def box_job(tmp_path: Path) -> Path:
    job = {
        "version": 2,
        "images": [
            {
                "name": "box",
                "shader": {
                    "source": str(SHADERS / "techniques" / "march.comp.glsl"),
                    "include_dirs": [str(SHADERS / "include"), str(SHADERS)],
                    "defines": {"VKVOL_VOLUME_KIND": "1"},
                },
                "width": 32,
                "height": 24,
                "camera": {"eye": [2, 1, 3], "target": [0, 0, 0], "fov_y_deg": 40},
                "volume": {"bounds_min": [-1, -1, -1], "bounds_max": [1, 1, 1], "density": 1},
                "render": {"steps": 16, "mode": "absorption"},
            }
        ],
    }
    path = tmp_path / "job.json"
    path.write_text(json.dumps(job))
    return path


def run(*args: object, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(a) for a in args],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, **(env or {})},
    )


def test_devices_lists_lavapipe(runner: Path) -> None:
    listed = run(runner, "devices", "--json")
    assert listed.returncode == 0, listed.stderr
    devices = json.loads(listed.stdout)
    assert any(d["driver_name"] == "llvmpipe" and d["type"] == "cpu" for d in devices), devices


def test_device_selection_by_name_and_a_bad_selector(runner: Path, tmp_path: Path) -> None:
    job = box_job(tmp_path)
    by_name = run(runner, "render", job, "--out", tmp_path / "a", "--device", "LLVMPIPE")
    assert by_name.returncode == 0, by_name.stderr
    manifest = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert manifest["device"]["driver_name"] == "llvmpipe"

    missing = run(runner, "render", job, "--out", tmp_path / "b", "--device", "no-such-gpu")
    assert missing.returncode == 3
    assert "--device no-such-gpu: no such Vulkan device (available: 0:" in missing.stderr
    assert not (tmp_path / "b").exists()


def test_validation_fails_the_render_on_any_layer_message(runner: Path, tmp_path: Path) -> None:
    """Best-practices checks make the real layer speak; --validation must turn that into exit 4."""
    job = box_job(tmp_path)
    layer_env = {"VK_LAYER_ENABLES": "VK_VALIDATION_FEATURE_ENABLE_BEST_PRACTICES_EXT"}
    noisy = run(runner, "render", job, "--out", tmp_path / "noisy", "--validation", env=layer_env)
    assert noisy.returncode == 4, noisy.stderr
    assert "vkvol-runner: validation: " in noisy.stderr
    assert "[vkvol." in noisy.stderr  # objects carry debug names in the messages
    manifest = json.loads((tmp_path / "noisy" / "manifest.json").read_text())
    assert manifest["validation"]["enabled"] is True
    assert manifest["validation"]["messages"] > 0

    clean = run(runner, "render", job, "--out", tmp_path / "clean", "--validation")
    assert clean.returncode == 0, clean.stderr
    manifest = json.loads((tmp_path / "clean" / "manifest.json").read_text())
    assert manifest["validation"] == {"enabled": True, "messages": 0}


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to switch to an unprivileged user")
def test_setup_as_non_root_prints_the_install_command(tmp_path: Path) -> None:
    setpriv = shutil.which("setpriv")
    assert setpriv, "setpriv (util-linux) is part of every Debian system"
    done = run(
        setpriv,
        "--reuid=65534",
        "--regid=65534",
        "--clear-groups",
        REPO_ROOT / "scripts" / "setup.sh",
        env={"VKVOL_SETUP_EXTRA_PACKAGES": "vkvol-no-such-package"},
    )
    assert done.returncode == 1
    assert "these Debian packages are missing: vkvol-no-such-package" in done.stderr
    assert "sudo apt-get update && sudo apt-get install -y vkvol-no-such-package" in done.stderr


def test_no_vulkan_driver_is_a_clear_error(runner: Path, tmp_path: Path) -> None:
    no_driver = {"VK_ICD_FILENAMES": str(tmp_path / "no-such-icd.json")}
    rendered = run(runner, "render", box_job(tmp_path), "--out", tmp_path / "out", env=no_driver)
    assert rendered.returncode == 3
    assert "no Vulkan driver" in rendered.stderr
    assert "mesa-vulkan-drivers" in rendered.stderr
    assert not (tmp_path / "out").exists()
    listed = run(runner, "devices", env=no_driver)
    assert listed.returncode == 3
    assert "cannot list Vulkan devices" in listed.stderr


def test_a_module_that_samples_a_ramp_the_image_does_not_name(runner: Path, tmp_path: Path) -> None:
    job = json.loads(box_job(tmp_path).read_text())
    job["images"][0]["shader"]["defines"]["VKVOL_VOLUME_KIND"] = "2"  # the fireball samples a LUT
    job["luts"] = {"gradient": [[1, 1, 1, 1], [0, 0, 0, 0]]}  # there, but not named by the image
    path = tmp_path / "no-lut.json"
    path.write_text(json.dumps(job))
    done = run(runner, "render", path, "--out", tmp_path / "out")
    assert done.returncode == 2
    assert "reads a colour ramp (volume.lut), but the image names none" in done.stderr
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").glob("*.exr"))
