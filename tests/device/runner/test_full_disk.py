"""A full disk while the runner writes: every write is checked and names its file and errno, an
image is its EXR and its PNG or neither, and nothing is left half-written. Before, a full disk
during the PNG left a truncated preview in place and the error read `manifest.json: cannot
write` with no reason. The disk is a small tmpfs (tests run as root, as CI does)."""

from __future__ import annotations

import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from support.jobs import job_dict
from support.paths import SCENES
from support.runner import run_runner, write_job_file
from vkvol.scene import load_scene


@pytest.fixture
def tiny_disk(tmp_path: Path) -> Iterator[Callable[[int], Path]]:
    mounted: list[Path] = []

    def mount(kib: int) -> Path:
        point = tmp_path / f"disk{len(mounted)}"
        point.mkdir()
        done = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={kib}k", "tmpfs", str(point)],
            capture_output=True, text=True,
        )  # fmt: skip
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
        mounted.append(point)
        return point

    yield mount
    for point in mounted:
        subprocess.run(["umount", str(point)], check=False)


def box_job(folder: Path) -> Path:
    """The box at 320 x 240: a 432 KiB EXR and a 20 KiB PNG."""
    job = job_dict(load_scene(SCENES / "homogeneous-box.toml"), "box", folder)
    return write_job_file(job, folder)


def files_in(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


@pytest.mark.parametrize(
    ("kib", "failing"),
    [(448, "box.png"), (300, "box.exr"), (452, "manifest.json")],
    ids=["png", "exr", "manifest"],
)
def test_a_full_disk_is_named_and_leaves_no_half_image(
    runner: Path, tmp_path: Path, tiny_disk: Callable[[int], Path], kib: int, failing: str
) -> None:
    job = box_job(tmp_path / "job")
    out = tiny_disk(kib) / "out"
    done = run_runner("render", job, "--out", out, runner=runner)
    assert done.returncode == 2, done.describe()
    assert f"{out / failing}: cannot" in done.stderr, done.stderr
    assert "No space left on device" in done.stderr, done.stderr
    left = files_in(out)
    assert not [name for name in left if name.startswith(".")], f"temporary files left: {left}"
    if failing != "manifest.json":
        assert left == [], f"a half image was left: {left}"
    else:
        assert left == ["box.exr", "box.png"], left
