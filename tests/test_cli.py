"""The `vkvol` command line against a stand-in runner: arguments, output, exit codes."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support import SCENES, run_cli
from vkvol.cli import main
from vkvol.runner import RunnerError, find_runner, run_render

# A stand-in for vkvol-runner: records its arguments, prints the events of docs/job-format.md
# and writes a manifest, or fails the way the real one does.
FAKE_RUNNER = """\
import json, pathlib, sys
args = sys.argv[1:]
out = pathlib.Path(args[args.index("--out") + 1])
pathlib.Path({record!r}).write_text(json.dumps(args))
mode = {mode!r}
if mode == "fail":
    print(json.dumps({{"event": "start"}}), flush=True)
    sys.stderr.write("vkvol-runner: error: shader.glsl:3: boom\\n")
    sys.exit(3)
if mode == "hang":
    import os, time
    pathlib.Path({record!r} + ".pid").write_text(str(os.getpid()))
    print(json.dumps({{"event": "start"}}), flush=True)
    time.sleep(60)
if mode == "no-done":
    print("not json at all", flush=True)
    sys.exit(0)
job = json.loads(pathlib.Path(args[1]).read_text())
count = len(job["images"])
print(json.dumps({{"event": "start", "images": count, "device": "Fake GPU", "driver": "fake"}}),
      flush=True)
print(json.dumps({{"event": "compiled", "shader": "abc", "technique": "compute",
                  "source": "march.comp.glsl", "defines": {{}}, "cached": False, "ms": 1.0}}),
      flush=True)
images = []
for index, image in enumerate(job["images"]):
    name = image["name"]
    (out / (name + ".exr")).write_bytes(b"exr")
    (out / (name + ".png")).write_bytes(b"png")
    times = {{"name": name, "index": index, "exr": name + ".exr", "png": name + ".png",
             "width": image["width"], "height": image["height"], "gpu_ms": 1.25,
             "gpu_ms_runs": [1.25], "cpu_ms": 2.0, "samples": 10, "samples_per_second": 8000.0,
             "shader_hash": "abc", "technique": "compute"}}
    images.append({{**times, "defines": {{}}, "metadata": image.get("metadata", {{}})}})
    print(json.dumps({{**times, "event": "image", "images": count}}), flush=True)
manifest = {{"version": 1, "runner": "vkvol-runner fake",
            "device": {{"index": 0, "name": "Fake GPU", "type": "cpu", "driver_name": "fake",
                       "driver_info": "fake 1", "api_version": "1.3.0", "vendor_id": 0,
                       "device_id": 0}},
            "validation": {{"enabled": "--validation" in args, "messages": 0}},
            "wall_ms": 3.0, "repeat": 1, "warm_up": False,
            "pipelines": [{{"shader": "abc", "technique": "compute", "images": count,
                           "compile_ms": 1.0, "cached": False}}],
            "images": images}}
(out / "manifest.json").write_text(json.dumps(manifest))
print(json.dumps({{"event": "done", "manifest": str(out / "manifest.json"),
                  "validation_messages": 0, "wall_ms": 3.0}}), flush=True)
"""


def fake_runner(tmp_path: Path, mode: str = "ok") -> tuple[Path, Path]:
    record = tmp_path / "runner-args.json"
    path = tmp_path / "fake-runner"
    path.write_text(f"#!{sys.executable}\n" + FAKE_RUNNER.format(record=str(record), mode=mode))
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return path, record


@pytest.fixture
def fake(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    path, record = fake_runner(tmp_path)
    monkeypatch.setenv("VKVOL_RUNNER", str(path))
    return record


def test_render_success_reports_outputs(
    fake: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code = main(["render", str(SCENES / "fireball.toml"), "--out", str(out), "--validation",
                 "--device", "1", "--set", "image.width=64"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert json.loads(fake.read_text()) == [
        "render",
        str(out / "job.json"),
        "--out",
        str(out),
        "--validation",
        "--device",
        "1",
    ]
    job = json.loads((out / "job.json").read_text())
    assert job["images"][0]["width"] == 64
    assert job["images"][0]["name"] == "fireball"
    assert str(out / "fireball.exr") in captured.out
    assert str(out / "fireball.png") in captured.out
    assert str(out / "manifest.json") in captured.out
    assert "1.250 ms" in captured.out
    assert "Fake GPU" in captured.out


def test_render_without_options(fake: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["render", str(SCENES / "homogeneous-box.toml"), "--out", str(out)]) == 0
    assert json.loads(fake.read_text()) == ["render", str(out / "job.json"), "--out", str(out)]


def test_runner_failure_passes_exit_code_and_stderr(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    path, _ = fake_runner(tmp_path, "fail")
    monkeypatch.setenv("VKVOL_RUNNER", str(path))
    code = main(["render", str(SCENES / "fireball.toml"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 3
    assert "vkvol-runner: error: shader.glsl:3: boom" in err
    assert "vkvol: error: vkvol-runner failed with exit code 3" in err


def test_runner_without_done_event_is_an_error(tmp_path: Path) -> None:
    path, _ = fake_runner(tmp_path, "no-done")
    job = tmp_path / "job.json"
    job.write_text('{"version": 2, "images": []}')
    with pytest.raises(RunnerError, match="without a 'done' event.*not json at all"):
        run_render(job, tmp_path, runner=path)


def test_missing_runner_says_run_make(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("VKVOL_RUNNER", raising=False)
    with pytest.raises(Exception, match="run `make`"):
        find_runner(tmp_path)
    monkeypatch.setenv("VKVOL_RUNNER", str(tmp_path / "nothing"))
    code = main(["render", str(SCENES / "fireball.toml"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith("vkvol: error: the runner ") and "nothing" in err


def test_scene_error_exits_2(
    fake: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["render", str(SCENES / "fireball.toml"), "--out", str(tmp_path / "out"),
                 "--set", "render.steps=0", "--set", "volume.densty=1"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2
    lines = err.splitlines()
    assert all(line.startswith("vkvol: error: ") for line in lines), err
    assert any("render.steps = 0" in line for line in lines)
    assert any("volume.densty: unknown key" in line for line in lines)
    assert not fake.exists(), "the runner must not run for a bad scene"
    assert not (tmp_path / "out").exists()


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["render", str(SCENES / "fireball.toml")]) == 2
    assert "--out" in capsys.readouterr().err
    assert main([]) == 2
    assert main(["--version"]) == 0


def test_python_dash_m(tmp_path: Path) -> None:
    path, _ = fake_runner(tmp_path)
    completed = run_cli("render", SCENES / "fireball.toml", "--out", tmp_path / "o", runner=path)
    assert completed.returncode == 0, completed.describe()
    assert str(tmp_path / "o" / "fireball.exr") in completed.stdout


def test_console_script_is_installed() -> None:
    script = Path(sys.executable).parent / "vkvol"
    assert script.is_file() and os.access(script, os.X_OK)


def test_sigterm_stops_the_runner(tmp_path: Path) -> None:
    path, record = fake_runner(tmp_path, "hang")
    pid_file = Path(f"{record}.pid")
    env = dict(os.environ, VKVOL_RUNNER=str(path))
    command = [sys.executable, "-m", "vkvol", "render", str(SCENES / "fireball.toml"),
               "--out", str(tmp_path / "out")]  # fmt: skip
    process = subprocess.Popen(command, env=env, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while not pid_file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert pid_file.exists(), "the stand-in runner never started"
        runner_pid = int(pid_file.read_text())
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=30) == 128 + signal.SIGTERM
    finally:
        if process.poll() is None:
            process.kill()
        process.communicate()
    # The runner was killed and reaped by vkvol: its pid no longer exists.
    with pytest.raises(ProcessLookupError):
        os.kill(runner_pid, 0)
