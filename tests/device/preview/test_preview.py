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
from vkvol.files import read_rgba
from vkvol.metrics import compare
from vkvol.scene import load_scene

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
            start_new_session=True,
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

    def kill(self) -> None:
        """Ends xvfb-run, its X server and the preview, if still running (a failed test)."""
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.communicate()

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
    try:
        drive_a_session(preview, job)
    finally:
        preview.kill()


def drive_a_session(preview: Preview, job: Path) -> None:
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


def test_a_slow_frame_is_shown_smaller_while_the_camera_moves_then_refined(
    render_scene: RenderScene,
) -> None:
    done = render_scene(
        SCENES / "fireball.toml", "image.width=160", "image.height=120", "render.steps=1024"
    )
    preview = Preview(done.out_dir / "job.json")
    try:
        full = preview.wait_for("frame")
        assert not full["reduced"] and full["gpu_ms"] > 40, full  # slow enough to be reduced
        preview.send(cmd="orbit", dx=30, dy=0)
        moving = preview.wait_for("frame")
        assert moving["reduced"], moving
        assert moving["width"] < 160 and moving["height"] < 120
        refined = preview.wait_for("frame")  # no more moves: the full image follows
        assert not refined["reduced"] and (refined["width"], refined["height"]) == (160, 120)
        preview.send(cmd="quit")
        assert preview.wait_for("quit")["validation_messages"] == 0
    finally:
        preview.kill()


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


def vkvol_preview(scene: Path, out: Path) -> Preview:
    """`vkvol preview SCENE --out OUT` under xvfb-run, small, with validation layers; its stdout
    (the window's events, relayed) read as JSON, its stdin passed to the window."""
    vkvol = REPO_ROOT / ".venv" / "bin" / "vkvol"
    command = ["xvfb-run", "-a", "-s", "-screen 0 800x600x24", str(vkvol), "preview", str(scene)]
    command += ["--out", str(out), "--validation"]
    command += ["--set", "image.width=96", "--set", "image.height=64"]
    preview = Preview.__new__(Preview)
    preview.process = subprocess.Popen(
        command,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    preview.events = queue.Queue()
    preview.seen = []
    threading.Thread(target=preview._read, daemon=True).start()
    return preview


def test_vkvol_preview_reloads_a_saved_scene_and_shows_a_broken_one(tmp_path: Path) -> None:
    scene = tmp_path / "fireball.toml"
    text = (SCENES / "fireball.toml").read_text(encoding="utf-8")
    scene.write_text(text, encoding="utf-8")
    preview = vkvol_preview(scene, tmp_path / "out")
    try:
        preview.wait_for("frame")
        time.sleep(1.1)  # a modification time the file system tells apart
        scene.write_text(text.replace("density = ", "density = 2 * 0 + "), encoding="utf-8")
        assert "fireball.toml" in preview.wait_for("error")["message"]
        scene.write_text(text + "\n# saved again\n", encoding="utf-8")
        preview.wait_for("reloaded")
        preview.wait_for("frame")
        preview.send(cmd="quit")
        assert preview.wait_for("quit")["validation_messages"] == 0
        preview.finish()
        assert preview.process.returncode == 0
    finally:
        preview.kill()


def test_a_saved_user_function_reloads_and_its_compile_error_names_its_line(
    tmp_path: Path,
) -> None:
    """The user-volume scene copied with its GLSL: a misspelt call saved into the function shows
    the compiler's error at that file and line, the last good frame staying; the fixed file
    reloads."""
    shutil.copy(SCENES / "user-volume.toml", tmp_path / "user-volume.toml")
    (tmp_path / "user").mkdir()
    glsl = tmp_path / "user" / "soft_sphere.glsl"
    good = (SCENES / "user" / "soft_sphere.glsl").read_text(encoding="utf-8")
    glsl.write_text(good, encoding="utf-8")
    line = next(n for n, text in enumerate(good.splitlines(), 1) if "float s = max(" in text)
    preview = vkvol_preview(tmp_path / "user-volume.toml", tmp_path / "out")
    try:
        preview.wait_for("frame")
        time.sleep(1.1)  # a modification time the file system tells apart
        glsl.write_text(good.replace("float s = max(", "float s = maxx("), encoding="utf-8")
        error = preview.wait_for("error")["message"]  # the staged copy's name, at first
        assert f"soft_sphere.glsl:{line}" in error and "maxx" in error, error
        renamed = preview.wait_for("error")["message"]  # shown again with the user's name
        assert f"{glsl}:{line}" in renamed, renamed
        start = len(preview.seen)
        preview.send(cmd="frames", count=1)
        preview.wait_for("frames_done")
        assert preview.frames_since(start), "the last good scene no longer renders"
        glsl.write_text(good + "\n// saved again\n", encoding="utf-8")
        preview.wait_for("reloaded")
        preview.send(cmd="quit")
        assert preview.wait_for("quit")["validation_messages"] == 0
    finally:
        preview.kill()


def test_a_screenshot_is_what_vkvol_render_makes_of_its_toml(tmp_path: Path) -> None:
    """The technique changed, the camera orbited and zoomed, the steps and density changed,
    then a screenshot: the
    TOML `vkvol preview` writes beside it, rendered headless by `vkvol render`, gives the
    screenshot's image (mean FLIP <= 0.01)."""
    preview = vkvol_preview(SCENES / "fireball.toml", tmp_path / "out")
    try:
        preview.wait_for("frame")
        preview.send(cmd="key", key="t")  # the next technique: the scene is built again
        preview.wait_for("reloaded")
        preview.send(cmd="orbit", dx=60, dy=-25)
        preview.send(cmd="zoom", steps=2)
        preview.send(cmd="key", key="=")
        preview.send(cmd="key", key="]")
        preview.send(cmd="key", key="s")
        shot = preview.wait_for("screenshot")
        toml = Path(shot["exr"]).with_suffix(".toml")
        for _ in range(100):  # written by vkvol preview once it has read the event
            if toml.is_file():
                break
            time.sleep(0.1)
        preview.send(cmd="quit")
        assert preview.wait_for("quit")["validation_messages"] == 0
        stderr = preview.finish()
        assert preview.process.returncode == 0, stderr
    finally:
        preview.kill()
    assert f"vkvol render {toml}" in stderr
    values = shot["values"]
    original = load_scene(SCENES / "fireball.toml")
    assert values["render"]["steps"] == 2 * original.render.steps
    assert values["camera"]["eye"] != list(original.camera.eye)
    assert load_scene(toml).render.technique == "fragment"

    vkvol = REPO_ROOT / ".venv" / "bin" / "vkvol"
    done = subprocess.run(
        [str(vkvol), "render", str(toml), "--out", str(tmp_path / "again"), "--validation"],
        capture_output=True,
        text=True,
        timeout=WAIT_S,
    )
    assert done.returncode == 0, done.stderr
    again = read_rgba(tmp_path / "again" / f"{toml.stem}.exr")
    assert compare(read_rgba(Path(shot["exr"])), again).flip <= 0.01
