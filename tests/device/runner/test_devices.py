"""The runner's devices: lavapipe is listed, `--device` chooses by name (any case) and a
selector that names none is refused with the list, a missing Vulkan driver is a clear error, and
the set-up script run as a non-root user prints the command that installs what is missing."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from support.jobs import image_spec, job_of
from support.paths import REPO_ROOT
from support.runner import checked_render, run, run_runner, write_job_file


def box_job(folder: Path) -> Path:
    image = image_spec("box", camera={"eye": [2, 1, 3], "target": [0, 0, 0], "fov_y_deg": 40})
    return write_job_file(job_of(image), folder)


def test_devices_lists_lavapipe(runner: Path) -> None:
    listed = run_runner("devices", "--json", runner=runner)
    assert listed.returncode == 0, listed.describe()
    devices = json.loads(listed.stdout)
    assert any(d["driver_name"] == "llvmpipe" and d["type"] == "cpu" for d in devices), devices
    assert [d["index"] for d in devices] == list(range(len(devices)))


def test_device_selection_by_name_and_a_bad_selector(runner: Path, tmp_path: Path) -> None:
    job = box_job(tmp_path)
    by_name = run_runner("render", job, "--out", tmp_path / "a", "--device", "LLVMPIPE")
    render = checked_render(by_name, tmp_path / "a", validation=False)
    assert render.manifest.device.driver_name == "llvmpipe"
    by_index = run_runner("render", job, "--out", tmp_path / "i", "--device", "0")
    assert checked_render(by_index, tmp_path / "i", validation=False).manifest.device.index == 0

    missing = run_runner("render", job, "--out", tmp_path / "b", "--device", "no-such-gpu")
    assert missing.returncode == 3, missing.describe()
    assert "--device no-such-gpu: no such Vulkan device (available: 0:" in missing.stderr
    assert not (tmp_path / "b").exists()


def test_no_vulkan_driver_is_a_clear_error(runner: Path, tmp_path: Path) -> None:
    no_driver = {"VK_ICD_FILENAMES": str(tmp_path / "no-such-icd.json")}
    rendered = run_runner("render", box_job(tmp_path), "--out", tmp_path / "out", env=no_driver)
    assert rendered.returncode == 3, rendered.describe()
    assert "no Vulkan driver" in rendered.stderr
    assert "mesa-vulkan-drivers" in rendered.stderr
    assert not (tmp_path / "out").exists()
    listed = run_runner("devices", env=no_driver)
    assert listed.returncode == 3, listed.describe()
    assert "cannot list Vulkan devices" in listed.stderr


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to switch to an unprivileged user")
def test_setup_as_non_root_prints_the_install_command() -> None:
    setpriv = shutil.which("setpriv")
    assert setpriv, "setpriv (util-linux) is part of every Debian system"
    done = run(
        [setpriv, "--reuid=65534", "--regid=65534", "--clear-groups",
         REPO_ROOT / "scripts" / "setup.sh"],
        env={**os.environ, "VKVOL_SETUP_EXTRA_PACKAGES": "vkvol-no-such-package"},
    )  # fmt: skip
    assert done.returncode == 1, done.describe()
    assert "these Debian packages are missing: vkvol-no-such-package" in done.stderr
    assert "sudo apt-get update && sudo apt-get install -y vkvol-no-such-package" in done.stderr
