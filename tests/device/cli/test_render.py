"""`vkvol render` end to end with the real runner: the job it writes and the options it passes
(seen in the manifest: the validation layers, the device), what it prints, its exit codes for a
bad scene and a bad command line, `python -m vkvol` and the console script, a missing runner, and
SIGTERM stopping the runner it started."""

from __future__ import annotations

import fcntl
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.paths import REPO_ROOT, SCENES
from support.runner import read_manifest, run_cli
from vkvol.cli import main
from vkvol.runner import RunnerNotFoundError, find_runner


def test_render_reports_its_outputs_and_passes_its_options(
    runner: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setenv("VKVOL_RUNNER", str(runner))
    out = tmp_path / "out"
    code = main(["render", str(SCENES / "fireball.toml"), "--out", str(out), "--validation",
                 "--device", "0", "--set", "image.width=64", "--set", "image.height=48",
                 "--set", "render.steps=16"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    job = json.loads((out / "job.json").read_text())
    assert job["images"][0]["width"] == 64 and job["images"][0]["name"] == "fireball"
    manifest = read_manifest(out)
    assert manifest.validation.enabled is True and manifest.validation.messages == 0
    assert manifest.device.index == 0
    (entry,) = manifest.images
    assert (entry.width, entry.height) == (64, 48)
    assert captured.out.splitlines() == [
        f"vkvol: rendered fireball (64x48) in {entry.gpu_ms:.3f} ms GPU on {manifest.device.name}",
        f"  exr:      {out / 'fireball.exr'}",
        f"  png:      {out / 'fireball.png'}",
        f"  manifest: {out / 'manifest.json'}",
    ]


def test_render_without_options_turns_no_validation_on(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    done = run_cli("render", SCENES / "homogeneous-box.toml", "--out", out, "--set",
                   "image.width=32", "--set", "image.height=24", runner=runner)  # fmt: skip
    assert done.returncode == 0, done.describe()
    assert read_manifest(out).validation.enabled is False
    assert str(out / "homogeneous-box.exr") in done.stdout


def test_a_relative_out_gives_a_relative_manifest_path(runner: Path, tmp_path: Path) -> None:
    # As docs/job-format.md says of the done event: DIR/manifest.json as DIR was given.
    out = Path(os.path.relpath(tmp_path / "out", REPO_ROOT))  # run_cli runs in the checkout
    done = run_cli("render", SCENES / "homogeneous-box.toml", "--out", out, "--set",
                   "image.width=16", "--set", "image.height=12", runner=runner)  # fmt: skip
    assert done.returncode == 0, done.describe()
    assert done.stdout.splitlines()[-1] == f"  manifest: {out / 'manifest.json'}"
    assert not out.is_absolute()


def test_missing_runner_says_run_make(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("VKVOL_RUNNER", raising=False)
    with pytest.raises(RunnerNotFoundError, match="run `make`"):
        find_runner(tmp_path)
    monkeypatch.setenv("VKVOL_RUNNER", str(tmp_path / "nothing"))
    code = main(["render", str(SCENES / "fireball.toml"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith("vkvol: error: the runner ") and "nothing" in err


def test_a_scene_error_exits_2_before_the_runner_is_looked_for(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # No runner to be found: had vkvol looked for it, the exit would be 1 and say so.
    monkeypatch.setenv("VKVOL_RUNNER", str(tmp_path / "no-runner"))
    code = main(["render", str(SCENES / "fireball.toml"), "--out", str(tmp_path / "out"),
                 "--set", "render.steps=0", "--set", "volume.densty=1"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2
    lines = err.splitlines()
    assert all(line.startswith("vkvol: error: ") for line in lines), err
    assert any("render.steps = 0" in line for line in lines)
    assert any("volume.densty: unknown key" in line for line in lines)
    assert "runner" not in err
    assert not (tmp_path / "out").exists()


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["render", str(SCENES / "fireball.toml")]) == 2
    assert "--out" in capsys.readouterr().err
    assert main([]) == 2
    assert main(["--version"]) == 0


def test_python_dash_m(runner: Path, tmp_path: Path) -> None:
    sets = ["--set", "image.width=16", "--set", "image.height=16"]
    done = run_cli(
        "render", SCENES / "fireball.toml", "--out", tmp_path / "o", *sets, runner=runner
    )
    assert done.returncode == 0, done.describe()
    assert str(tmp_path / "o" / "fireball.exr") in done.stdout


def test_console_script_is_installed() -> None:
    script = Path(sys.executable).parent / "vkvol"
    assert script.is_file() and os.access(script, os.X_OK)


def children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(child) for child in path.read_text().split()] if path.exists() else []


def _start_long_render(runner: Path, out: Path) -> tuple[subprocess.Popen[str], int]:
    """`vkvol render` of a render long enough to be stopped (a large fireball at many steps, no
    validation) in its own process group, once its runner has started: the process and the
    runner's pid."""
    command = [sys.executable, "-m", "vkvol", "render", str(SCENES / "fireball.toml"),
               "--out", str(out), "--set", "image.width=1536",
               "--set", "image.height=1536", "--set", "render.steps=4096"]  # fmt: skip
    env = dict(os.environ, VKVOL_RUNNER=str(runner))
    process = subprocess.Popen(
        command, env=env, cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    started: list[int] = []
    while not started and time.monotonic() < deadline and process.poll() is None:
        started = children(process.pid)
        time.sleep(0.05)
    if not started:
        os.killpg(process.pid, signal.SIGKILL)
        pytest.fail(f"the runner never started: {process.communicate()}")
    (runner_pid,) = started
    assert Path(f"/proc/{runner_pid}/exe").resolve() == runner.resolve()
    time.sleep(0.5)  # into the render
    return process, runner_pid


def _stop(process: subprocess.Popen[str], runner_pid: int, how: int) -> tuple[str, str]:
    """Send `how` (to the process, or for SIGINT to its group as Ctrl-C does) and wait; asserts
    that the runner was stopped and reaped: its pid no longer exists."""
    try:
        if how == signal.SIGINT:
            os.killpg(process.pid, signal.SIGINT)
        else:
            process.send_signal(how)
        stdout, stderr = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
    with pytest.raises(ProcessLookupError):
        os.kill(runner_pid, 0)
    return stdout, stderr


def test_sigterm_stops_the_runner(runner: Path, tmp_path: Path) -> None:
    process, runner_pid = _start_long_render(runner, tmp_path / "out")
    _stop(process, runner_pid, signal.SIGTERM)
    assert process.returncode == 128 + signal.SIGTERM
    assert not list((tmp_path / "out").glob("*.exr")), "stopped before it wrote an image"


def test_ctrl_c_stops_the_runner_in_one_line(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    process, runner_pid = _start_long_render(runner, out)
    stdout, stderr = _stop(process, runner_pid, signal.SIGINT)
    assert process.returncode == 130, stderr
    assert stderr == (
        f"vkvol: error: interrupted: vkvol-runner was stopped before it finished rendering "
        f"{SCENES / 'fireball.toml'} into {out}\n"
    )
    assert not list(out.glob("*.exr")) and not (out / "manifest.json").exists()


def test_a_render_does_not_replace_a_sweeps_folder_unless_asked(
    runner: Path, tmp_path: Path
) -> None:
    """Before, `vkvol render` into a sweep's folder replaced its job.json and manifest.json."""
    out = tmp_path / "sweep"
    small = ["--set", "image.width=16", "--set", "image.height=16"]
    box = SCENES / "homogeneous-box.toml"
    swept = run_cli("sweep", box, "--out", out, "--param", "render.steps=4,8", "--repeat", "1",
                    *small, runner=runner)  # fmt: skip
    assert swept.returncode == 0, swept.describe()
    before = {name: (out / name).read_bytes() for name in ("job.json", "manifest.json")}
    refused = run_cli("render", box, "--out", out, *small, runner=runner)
    assert refused.returncode == 1, refused.describe()
    assert f"{out} holds a sweep" in refused.stderr and "--overwrite" in refused.stderr
    assert {name: (out / name).read_bytes() for name in before} == before
    forced = run_cli("render", box, "--out", out, "--overwrite", *small, runner=runner)
    assert forced.returncode == 0, forced.describe()
    assert (out / "homogeneous-box.exr").is_file()


def test_a_render_waits_for_no_one_writing_the_same_folder(runner: Path, tmp_path: Path) -> None:
    """Every writer of a folder takes the same lock (the folder's own flock, as a sweep takes
    it): a render into a folder being written is refused at once, nothing written."""
    out = tmp_path / "busy"
    out.mkdir()
    descriptor = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        busy = run_cli("render", SCENES / "homogeneous-box.toml", "--out", out, runner=runner)
    finally:
        os.close(descriptor)
    assert busy.returncode == 1, busy.describe()
    assert f"another vkvol process is writing into {out}" in busy.stderr
    assert list(out.iterdir()) == []
