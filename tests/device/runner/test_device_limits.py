"""A job too large for the device is refused at once, before any volume is read or anything
allocated, with the size, the device's limit and what to lower: a 16384 x 16384 image (allowed
by the schema) failed with ErrorOutOfDeviceMemory, and a 1024^3 f32 volume was read for 26 s
(4.4 GB) before the same error."""

from __future__ import annotations

import json
import time
from pathlib import Path

from support.images import outputs_in
from support.jobs import job_of, texture_image
from support.paths import SCENES
from support.runner import (
    assert_runner_error,
    render_job_failing,
    run_cli,
    run_runner,
    write_job_file,
)

EXIT_VULKAN = 3


def test_an_image_whose_target_passes_the_devices_largest_allocation_is_refused(
    runner: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    started = time.monotonic()
    done = run_cli(
        "render", SCENES / "homogeneous-box.toml", "--out", out,
        "--set", "image.width=16384", "--set", "image.height=16384", runner=runner,
    )  # fmt: skip
    assert done.returncode == EXIT_VULKAN, done.describe()
    assert "its 16384x16384 RGBA32F target is 4.0 GiB" in done.stderr
    assert "(maxMemoryAllocationSize of llvmpipe" in done.stderr
    assert "to at most 11585x11585 at this aspect" in done.stderr
    assert outputs_in(out) == []
    assert time.monotonic() - started < 30, "refused before anything was allocated"


def test_a_raw_volume_too_large_for_the_device_is_refused_before_it_is_read(
    runner: Path, tmp_path: Path
) -> None:
    """A 4 GiB sparse file: reading it would take tens of seconds; it is refused in a few."""
    volume = tmp_path / "huge.raw"
    with open(volume, "wb") as file:
        file.truncate(1024**3 * 4)
    texture = {"path": "huge.raw", "dims": [1024, 1024, 1024], "type": "f32"}
    image = texture_image("huge", "volume", [[-1, -1, -1], [1, 1, 1]])
    started = time.monotonic()
    completed = render_job_failing(
        job_of(image, textures={"volume": texture}), tmp_path, runner=runner
    )
    assert_runner_error(
        completed, EXIT_VULKAN, "textures.volume: 1024x1024x1024 voxels are 4.0 GiB",
        "maxMemoryAllocationSize", "store it as u8 or u16",
    )  # fmt: skip
    assert time.monotonic() - started < 10


def _huge_raw(folder: Path) -> Path:
    volume = folder / "huge.raw"
    with open(volume, "wb") as file:
        file.truncate(1024**3 * 4)  # sparse: no disk is used
    return volume


def test_check_with_a_device_holds_a_job_to_its_limits_without_reading_voxels(
    runner: Path, tmp_path: Path
) -> None:
    _huge_raw(tmp_path)
    texture = {"path": "huge.raw", "dims": [1024, 1024, 1024], "type": "f32"}
    image = texture_image("huge", "volume", [[-1, -1, -1], [1, 1, 1]])
    job = write_job_file(job_of(image, textures={"volume": texture}), tmp_path)
    plain = run_runner("check", job, runner=runner)
    assert plain.returncode == 0, plain.describe()  # the job itself is well formed
    on_device = run_runner("check", "--device", "", job, runner=runner)
    assert on_device.returncode == EXIT_VULKAN, on_device.describe()
    (line,) = [json.loads(text) for text in on_device.stdout.splitlines()]
    assert line["ok"] is False
    assert "textures.volume: 1024x1024x1024 voxels are 4.0 GiB" in line["error"]
    assert "maxMemoryAllocationSize" in line["error"]


def test_render_and_sweep_refuse_a_large_volume_before_staging_it(
    runner: Path, tmp_path: Path
) -> None:
    """Before, `vkvol render` hashed and copied the 4 GiB into inputs/ (39 s, 4.1 GB written)
    and only then did the runner refuse it."""
    volume = _huge_raw(tmp_path)
    scene = tmp_path / "huge.toml"
    text = (SCENES / "smoke-texture.toml").read_text(encoding="utf-8")
    scene.write_text(
        text.replace('"data/smoke64.raw"', json.dumps(str(volume)))
        .replace("dims = [64, 64, 64]", "dims = [1024, 1024, 1024]")
        .replace('type = "u8"', 'type = "f32"'),
        encoding="utf-8",
    )
    skipping = ["--set", "volume.empty_space_skipping=true"]  # its max grid reads every voxel
    for command in (["render", *skipping], ["sweep", "--param", "render.steps=8,16"]):
        out = tmp_path / command[0]
        done = run_cli(command[0], scene, "--out", out, *command[1:], runner=runner)
        assert done.returncode == EXIT_VULKAN, done.describe()
        assert f"{volume} (volume.file): 1024x1024x1024 voxels are 4.0 GiB" in done.stderr
        assert "points rendered before it" not in done.stderr
        assert not (out / "inputs").exists(), "nothing staged"
        assert not (out / "assets").exists(), "nothing baked from the voxels"
        assert outputs_in(out) == []
