"""vkvol-preview in a real X server (Xvfb) on lavapipe, with validation layers on, driven over its
stdin protocol: the window opens and renders, a resize makes a new swapchain, an edited job
reloads, a broken one is shown as an error while the last good scene stays, and it quits with
no validation message. Without a display it says so."""

from __future__ import annotations

import json
import os
import queue
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from support.paths import REPO_ROOT, SCENES
from support.runner import RenderScene, runner_path

WAIT_S = 120  # lavapipe with validation layers on 2 cores


def preview_path() -> Path:
    return runner_path().parent / "vkvol-preview"


class Preview:
    """vkvol-preview under xvfb-run, its stdout read as JSON events on a thread."""

    def __init__(self, job: Path, *args: str) -> None:
        assert shutil.which("xvfb-run"), "xvfb-run is missing: run `make` (scripts/setup.sh)"
        command = ["xvfb-run", "-a", "-s", "-screen 0 800x600x24", str(preview_path()), str(job)]
        self.process = subprocess.Popen(
            [*command, "--validation", *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.events: queue.Queue[dict[str, Any] | None] = queue.Queue()
        self.seen: list[dict[str, Any]] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.events.put(json.loads(line))
        self.events.put(None)

    def send(self, **command: Any) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(json.dumps(command) + "\n")
        self.process.stdin.flush()

    def wait_for(self, name: str) -> dict[str, Any]:
        while True:
            try:
                event = self.events.get(timeout=WAIT_S)
            except queue.Empty:
                seen = self.seen
                raise AssertionError(f"no {name} event within {WAIT_S} s; seen {seen}") from None
            if event is None:
                raise AssertionError(f"the preview ended before a {name} event: {self.finish()}")
            self.seen.append(event)
            if event["event"] == name:
                return event

    def frames_since(self, start: int) -> list[dict[str, Any]]:
        return [e for e in self.seen[start:] if e["event"] == "frame"]

    def finish(self) -> str:
        try:
            _, stderr = self.process.communicate(timeout=WAIT_S)
        except subprocess.TimeoutExpired:
            self.process.kill()
            _, stderr = self.process.communicate()
        return stderr


@pytest.fixture
def job(render_scene: RenderScene) -> Path:
    """A staged job folder of the fireball, small."""
    done = render_scene(SCENES / "fireball.toml", "image.width=96", "image.height=64")
    return done.out_dir / "job.json"


def edited(job: Path, name: str, change: Any) -> Path:
    data = json.loads(job.read_text(encoding="utf-8"))
    change(data)
    path = job.with_name(name)
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_it_renders_resizes_reloads_recovers_and_quits_clean(job: Path) -> None:
    preview = Preview(job)
    window = preview.wait_for("window")
    assert "llvmpipe" in window["device"]
    first = preview.wait_for("swapchain")
    assert (first["width"], first["height"]) == (96, 64)

    start = len(preview.seen)
    preview.send(cmd="frames", count=4)
    preview.wait_for("frames_done")
    frames = preview.frames_since(start)
    assert len(frames) >= 4
    assert all(f["presented"] and f["gpu_ms"] > 0 and f["samples"] > 0 for f in frames)
    assert all(f["cut_invocations"] == 0 and f["invalid_samples"] == 0 for f in frames)

    preview.send(cmd="resize", width=200, height=150)
    preview.send(cmd="frames", count=1)
    again = preview.wait_for("swapchain")
    assert (again["count"], again["width"], again["height"]) == (2, 200, 150)

    def denser(data: dict[str, Any]) -> None:
        data["images"][0]["volume"]["density"] *= 2

    denser_job = edited(job, "denser.json", denser)
    preview.send(cmd="reload", job=str(denser_job))
    assert preview.wait_for("reloaded")["job"] == str(denser_job)

    def broken(data: dict[str, Any]) -> None:
        data["images"][0]["volume"]["density"] = "thick"

    broken_job = edited(job, "broken.json", broken)
    preview.send(cmd="reload", job=str(broken_job))
    error = preview.wait_for("error")
    assert "broken.json" in error["message"] and "density" in error["message"], error
    assert not error.get("fatal", False)
    start = len(preview.seen)
    preview.send(cmd="frames", count=2)
    preview.wait_for("frames_done")
    assert len(preview.frames_since(start)) >= 2  # the last good scene still renders

    preview.send(cmd="error", message="scene.toml:3: the pipeline's own error")
    assert "scene.toml:3" in preview.wait_for("error")["message"]
    preview.send(cmd="reload", job=str(job))
    preview.wait_for("reloaded")

    preview.send(cmd="quit")
    done = preview.wait_for("quit")
    stderr = preview.finish()
    assert done["validation_messages"] == 0, stderr
    assert done["swapchains"] == 2
    assert preview.process.returncode == 0, stderr


def test_without_a_display_it_says_so(job: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run(
        [str(preview_path()), str(job)], env=env, capture_output=True, text=True, timeout=WAIT_S
    )
    assert done.returncode == 3, done.stderr
    assert "no display" in done.stderr


def test_only_the_preview_links_glfw() -> None:
    def linked(binary: Path) -> str:
        return subprocess.run(["ldd", str(binary)], capture_output=True, text=True).stdout

    assert "libglfw" in linked(preview_path())
    assert "libglfw" not in linked(runner_path())


def test_vkvol_preview_reloads_a_saved_scene_and_shows_a_broken_one(tmp_path: Path) -> None:
    scene = tmp_path / "fireball.toml"
    text = (SCENES / "fireball.toml").read_text(encoding="utf-8")
    scene.write_text(text, encoding="utf-8")
    vkvol = REPO_ROOT / ".venv" / "bin" / "vkvol"
    command = ["xvfb-run", "-a", "-s", "-screen 0 800x600x24", str(vkvol), "preview", str(scene)]
    command += ["--out", str(tmp_path / "out"), "--validation"]
    command += ["--set", "image.width=96", "--set", "image.height=64"]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    preview = Preview.__new__(Preview)
    preview.process = process
    preview.events = queue.Queue()
    preview.seen = []
    threading.Thread(target=preview._read, daemon=True).start()
    try:
        preview.wait_for("frame")
        time.sleep(1.1)  # a modification time the file system tells apart
        scene.write_text(text.replace("density = ", "density = 2 * 0 + "), encoding="utf-8")
        assert "fireball.toml" in preview.wait_for("error")["message"]
        scene.write_text(text + "\n# saved again\n", encoding="utf-8")
        preview.wait_for("reloaded")
        preview.wait_for("frame")
    finally:
        os.killpg(process.pid, signal.SIGTERM)
        process.communicate(timeout=WAIT_S)
