"""The one way the tests run `python -m vkvol` and `vkvol-runner`: with a timeout that kills the
whole process group, and, for a render, every contract checked on the way. Each stdout line of
the runner must be an event of `vkvol.job.manifest` (`parse_event`), in the order of
docs/job-format.md; the manifest is read through `Manifest` (no unknown key, none missing); the
validation layers are on by default and must stay silent."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import pytest
from vkvol.job.build import job_json
from vkvol.job.manifest import (
    CompiledEvent,
    DoneEvent,
    Event,
    FailedEvent,
    ImageEntry,
    ImageEvent,
    ImageTimes,
    Manifest,
    StartEvent,
    parse_event,
)
from vkvol.job.model import Job

from .images import outputs_in, read_exr
from .paths import REPO_ROOT

# Generous: lavapipe renders on the CPU, and the validation layers slow it further.
RENDER_TIMEOUT_S = 240

# The fields an image event and its manifest entry share.
_SHARED_IMAGE_FIELDS = tuple(ImageTimes.model_fields)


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


def run(
    command: Sequence[str | Path],
    *,
    env: dict[str, str] | None = None,
    timeout: float = RENDER_TIMEOUT_S,
) -> Completed:
    """Run a command to completion in the checkout; on timeout kill its whole process group
    (a `vkvol` process and the runner it started) and fail."""
    args = [str(c) for c in command]
    process = subprocess.Popen(
        args,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=REPO_ROOT,
        start_new_session=True,
    )
    try:
        stdout, stderr = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        stdout, stderr = process.communicate()
        pytest.fail(
            f"timed out after {timeout} s: {' '.join(args)}\n--- stdout\n{stdout}\n"
            f"--- stderr\n{stderr}"
        )
    return Completed(process.returncode, stdout, stderr)


def run_cli(
    *args: str | Path, runner: Path | None = None, env: dict[str, str] | None = None
) -> Completed:
    """`python -m vkvol ARGS`, with the runner under test (`VKVOL_RUNNER`) when given."""
    environment = dict(os.environ if env is None else env)
    if runner is not None:
        environment["VKVOL_RUNNER"] = str(runner)
    return run([sys.executable, "-m", "vkvol", *args], env=environment)


def run_runner(
    *args: str | Path | int | float,
    runner: Path | None = None,
    env: dict[str, str] | None = None,
) -> Completed:
    """`vkvol-runner ARGS`; `env` is added to the environment."""
    command = [runner or runner_path(), *map(str, args)]
    return run(command, env={**os.environ, **(env or {})})


# ---------------------------------------------------------------------------------------------
# Reading what a render returns, through the contract's models


def read_manifest(out_dir: Path) -> Manifest:
    """DIR/manifest.json through the one model of it."""
    return Manifest.model_validate_json((out_dir / "manifest.json").read_bytes())


def parse_events(stdout: str) -> list[Event]:
    """The runner's stdout, every non-blank line of which must be one event."""
    return [parse_event(json.loads(line)) for line in stdout.splitlines() if line.strip()]


def assert_validation_clean(manifest: Manifest) -> None:
    assert manifest.validation.enabled is True, manifest.validation
    assert manifest.validation.messages == 0, manifest.validation


def check_events(events: Sequence[Event], manifest: Manifest, out_dir: Path) -> None:
    """The protocol of docs/job-format.md: a `compiled` event per permutation, then `start`,
    an `image` (or `failed`) event per image in job order (as the manifest lists them), and
    `done` last."""
    kinds = [event.event for event in events]
    compiled = kinds.count("compiled")
    per_image = [k for k in kinds if k in ("image", "failed")]
    assert kinds == ["compiled"] * compiled + ["start"] + per_image + ["done"], kinds
    assert per_image.count("image") == len(manifest.images), kinds
    failed = [e for e in events if isinstance(e, FailedEvent)]
    assert [(e.name, e.index, e.message) for e in failed] == [
        (f.name, f.index, f.message) for f in manifest.failed
    ]
    order = [e.index for e in events if isinstance(e, ImageEvent | FailedEvent)]
    assert order == sorted(order), f"images out of job order: {order}"
    assert compiled == len(manifest.pipelines), (compiled, manifest.pipelines)
    assert {(e.shader, e.technique) for e in events if isinstance(e, CompiledEvent)} == {
        (p.shader, p.technique) for p in manifest.pipelines
    }
    (start,) = [e for e in events if isinstance(e, StartEvent)]
    assert start.images == len(manifest.images) and start.device == manifest.device.name
    images = [e for e in events if isinstance(e, ImageEvent)]
    for event, entry in zip(images, manifest.images, strict=True):
        assert event.images == len(manifest.images)
        shared = {key: getattr(event, key) for key in _SHARED_IMAGE_FIELDS}
        assert shared == {key: getattr(entry, key) for key in _SHARED_IMAGE_FIELDS}, entry.name
    done = events[-1]
    assert isinstance(done, DoneEvent)
    assert Path(done.manifest) == out_dir / "manifest.json", done.manifest
    assert done.validation_messages == manifest.validation.messages


@dataclass
class Render:
    """A finished render: its folder, the process's output, the manifest and the events (none
    for a render through `vkvol`, which reads them itself)."""

    out_dir: Path
    completed: Completed
    manifest: Manifest
    events: list[Event] = field(default_factory=list)

    def entry(self, image: int | str = 0) -> ImageEntry:
        """The manifest's entry of an image, by index or name."""
        if isinstance(image, int):
            return self.manifest.images[image]
        (found,) = [entry for entry in self.manifest.images if entry.name == image]
        return found

    @property
    def entries(self) -> dict[str, ImageEntry]:
        return {entry.name: entry for entry in self.manifest.images}

    def path(self, key: Literal["exr", "png"], image: int | str = 0) -> Path:
        """An output the manifest names, relative to DIR."""
        return self.out_dir / getattr(self.entry(image), key)

    def pixels(self, image: int | str = 0) -> npt.NDArray[np.float32]:
        return read_exr(self.path("exr", image))

    def all_pixels(self) -> dict[str, npt.NDArray[np.float32]]:
        return {entry.name: read_exr(self.out_dir / entry.exr) for entry in self.manifest.images}


def assert_finite(manifest: Manifest) -> None:
    """No image has a NaN or infinite pixel, and no sample an extinction the marches refused."""
    for entry in manifest.images:
        assert (entry.nonfinite_pixels, entry.invalid_samples) == (0, 0), entry


def checked_render(
    completed: Completed, out_dir: Path, *, validation: bool = True, finite: bool = True
) -> Render:
    """A runner render that succeeded, its events and manifest checked against the contract,
    and (unless `finite` is off) every pixel finite and every sample valid."""
    assert completed.returncode == 0, completed.describe()
    events = parse_events(completed.stdout)
    manifest = read_manifest(out_dir)
    check_events(events, manifest, out_dir)
    assert manifest.failed == [], manifest.failed
    if validation:
        assert_validation_clean(manifest)
    else:
        assert manifest.validation.enabled is False, manifest.validation
    for entry in manifest.images:
        assert (out_dir / entry.exr).is_file() and (out_dir / entry.png).is_file(), entry.name
    if finite:
        assert_finite(manifest)
    return Render(out_dir, completed, manifest, events)


def write_job_file(job: Job | dict[str, Any], folder: Path, name: str = "job.json") -> Path:
    """FOLDER/NAME holding the job (a model or the JSON object itself)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    document = job_json(job) if isinstance(job, Job) else job
    path.write_text(json.dumps(document, allow_nan=False), encoding="utf-8")
    return path


def render_job(
    job: Job | dict[str, Any],
    folder: Path,
    *args: str | Path,
    validation: bool = True,
    finite: bool = True,
    runner: Path | None = None,
    env: dict[str, str] | None = None,
) -> Render:
    """Write the job into FOLDER/job.json and render it into FOLDER/out with the runner,
    checking the events, the manifest and (by default) that the validation layers said
    nothing and that every pixel is finite."""
    job_path = write_job_file(job, folder)
    out_dir = folder / "out"
    flags = ["--validation"] if validation else []
    completed = run_runner(
        "render", job_path, "--out", out_dir, *flags, *args, runner=runner, env=env
    )
    return checked_render(completed, out_dir, validation=validation, finite=finite)


def render_scene(
    scene: Path,
    out_dir: Path,
    *overrides: str,
    validation: bool = True,
    runner: Path | None = None,
) -> Render:
    """`vkvol render SCENE --out DIR --validation --set ...`: it must succeed, with a manifest
    that reads as the model and silent validation layers."""
    sets = [arg for value in overrides for arg in ("--set", value)]
    flags = ["--validation"] if validation else []
    completed = run_cli("render", scene, "--out", out_dir, *flags, *sets, runner=runner)
    assert completed.returncode == 0, completed.describe()
    manifest = read_manifest(out_dir)
    if validation:
        assert_validation_clean(manifest)
    assert_finite(manifest)
    return Render(out_dir, completed, manifest)


# The fixtures' types (tests/conftest.py): render_scene(SCENE, "key=value", ...) and
# render_job(job, *runner_args).
RenderScene = Callable[..., Render]
RenderJob = Callable[..., Render]


def render_job_failing(
    job: Job | dict[str, Any] | str,
    folder: Path,
    *args: str | Path,
    runner: Path | None = None,
    env: dict[str, str] | None = None,
) -> Completed:
    """Render a job (a model, its JSON object, or the text of a job file) that the runner must
    refuse: it exits non-zero and leaves no image and no manifest in FOLDER/out."""
    if isinstance(job, str):
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "job.json").write_text(job, encoding="utf-8")
        job_path = folder / "job.json"
    else:
        job_path = write_job_file(job, folder)
    out_dir = folder / "out"
    completed = run_runner("render", job_path, "--out", out_dir, *args, runner=runner, env=env)
    assert completed.returncode != 0, completed.describe()
    assert outputs_in(out_dir) == [], f"a failed render left {outputs_in(out_dir)}"
    return completed


def assert_runner_error(completed: Completed, exit_code: int, *fragments: str) -> None:
    """The runner failed with `exit_code` and a `vkvol-runner: error:` naming each fragment."""
    assert completed.returncode == exit_code, completed.describe()
    assert "vkvol-runner: error:" in completed.stderr, completed.describe()
    for fragment in fragments:
        assert fragment in completed.stderr, f"{fragment!r} not named\n{completed.describe()}"
