"""Helpers shared by the end-to-end tests: run the CLI or the runner, read what they wrote."""

from __future__ import annotations

import json
import os
import re
import signal
import struct
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import OpenEXR
import pytest
from vkvol.job.build import build_job, job_json
from vkvol.job.stage import Stager

REPO_ROOT = Path(__file__).resolve().parents[1]
SCENES = REPO_ROOT / "scenes"
DATA = Path(__file__).resolve().parent / "data"
OUTPUT_SUFFIXES = (".exr", ".png")

# Generous: lavapipe renders on the CPU, and the validation layers slow it further.
RENDER_TIMEOUT_S = 240


def runner_path() -> Path:
    """The runner the tests use: `$VKVOL_RUNNER`, else the one `make` builds."""
    override = os.environ.get("VKVOL_RUNNER")
    return Path(override) if override else REPO_ROOT / "build" / "runner" / "vkvol-runner"


@dataclass
class Completed:
    returncode: int
    stdout: str
    stderr: str

    def describe(self) -> str:
        return f"exit {self.returncode}\n--- stdout\n{self.stdout}\n--- stderr\n{self.stderr}"


def run(command: Sequence[str | Path], env: dict[str, str] | None = None) -> Completed:
    """Run a command to completion; on timeout kill its whole process group and fail."""
    args = [str(c) for c in command]
    # A session of its own, so that a timeout also ends the runner a `vkvol` process started.
    process = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=REPO_ROOT,
        start_new_session=True,
    )
    try:
        stdout, stderr = process.communicate(timeout=RENDER_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        stdout, stderr = process.communicate()
        pytest.fail(
            f"timed out after {RENDER_TIMEOUT_S} s: {' '.join(args)}\n--- stdout\n{stdout}\n"
            f"--- stderr\n{stderr}"
        )
    return Completed(process.returncode, stdout, stderr)


def run_cli(*args: str | Path, runner: Path | None = None) -> Completed:
    """`python -m vkvol ARGS`, with the runner under test."""
    env = dict(os.environ)
    if runner is not None:
        env["VKVOL_RUNNER"] = str(runner)
    return run([sys.executable, "-m", "vkvol", *args], env=env)


def load_manifest(out_dir: Path) -> dict[str, Any]:
    manifest = json.loads((out_dir / "manifest.json").read_text(encoding="utf-8"))
    assert isinstance(manifest, dict)
    return manifest


def assert_validation_clean(manifest: dict[str, Any]) -> None:
    validation = manifest["validation"]
    assert validation["enabled"] is True, validation
    assert validation["messages"] == 0, validation


def job_dict(scene: Any, name: str, job_dir: Path, **options: Any) -> dict[str, Any]:
    """The JSON of the job `build_job` makes for a scene, its files staged into job_dir."""
    return job_json(build_job(scene, name, Stager(job_dir), **options))


# The volume keys every job carries, at their defaults (docs/job-format.md).
VOLUME_DEFAULTS: dict[str, Any] = {
    "color": [1.0, 1.0, 1.0], "noise_freq": 2.0, "noise_amp": 0.5, "distance_scale": 1.0,
    "octaves": 4, "time": 0.0, "time_scale": [0.0, 0.0, 0.0], "width": 0.4, "params": [],
}  # fmt: skip
STAGED_FILE = re.compile(r"inputs/[0-9a-f]{16}/[^/]+")
STAGED_SHADERS = re.compile(r"inputs/shaders-[0-9a-f]{16}")


def staged_shader_tree(shader: dict[str, Any]) -> str:
    """The staged shader tree (inputs/shaders-HASH) a job's shader names, checked to be one."""
    tree = shader["include_dirs"][1]
    assert STAGED_SHADERS.fullmatch(tree), tree
    assert shader["include_dirs"] == [f"{tree}/include", tree], shader
    return tree


def read_exr(path: Path) -> npt.NDArray[np.float32]:
    """An RGBA EXR as a (height, width, 4) float32 array, channels in R, G, B, A order."""
    with OpenEXR.File(str(path)) as exr:
        channels = exr.channels()
        assert "RGBA" in channels, f"{path}: channels {sorted(channels)}, expected R, G, B, A"
        pixels = np.asarray(channels["RGBA"].pixels)
    assert pixels.dtype == np.float32, f"{path}: {pixels.dtype}, expected 32-bit float"
    assert pixels.ndim == 3 and pixels.shape[2] == 4, f"{path}: shape {pixels.shape}"
    return pixels


def read_exr_header(path: Path) -> dict[str, Any]:
    with OpenEXR.File(str(path)) as exr:
        return dict(exr.header())


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk, after checking the signature."""
    head = path.read_bytes()[:33]
    assert head[:8] == PNG_SIGNATURE, f"{path}: not a PNG (starts {head[:8]!r})"
    length, chunk = struct.unpack(">I4s", head[8:16])
    assert chunk == b"IHDR" and length == 13, f"{path}: first chunk {chunk!r}, expected IHDR"
    width, height = struct.unpack(">II", head[16:24])
    return width, height


def outputs_in(out_dir: Path) -> list[str]:
    """Files a render may only leave behind when it succeeded."""
    if not out_dir.exists():
        return []
    return sorted(
        p.name
        for p in out_dir.iterdir()
        if p.suffix in OUTPUT_SUFFIXES or p.name == "manifest.json"
    )
