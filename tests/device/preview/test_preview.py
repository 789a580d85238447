"""vkvol-preview in a real X server (Xvfb) on lavapipe, with validation layers on, driven over its
stdin protocol: the window opens and renders, a resize makes a new swapchain, an edited job
reloads, a broken one is shown as an error while the last good scene stays, and it quits with
no validation message. What the window shows is read back from the X server; a window manager
(openbox) minimises and restores it. Without a display it says so."""

from __future__ import annotations

import json
import os
import queue
import select
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from support.paths import REPO_ROOT, SCENES
from support.runner import RenderScene, runner_path
from vkvol.files import read_rgba
from vkvol.metrics import compare
from vkvol.scene import load_scene

WAIT_S = 120  # lavapipe with validation layers on 2 cores


def preview_path() -> Path:
    return runner_path().parent / "vkvol-preview"


class XServer:
    """An Xvfb display of its own (the number it chose, read from -displayfd), with openbox as
    its window manager when asked, and what a window on it shows, read back from the server."""

    def __init__(self, window_manager: bool = False) -> None:
        assert shutil.which("Xvfb"), "Xvfb is missing: run `make` (scripts/setup.sh)"
        read, write = os.pipe()
        command = ["Xvfb", "-displayfd", str(write), "-screen", "0", "800x600x24"]
        self.server = subprocess.Popen(
            [*command, "-nolisten", "tcp"], pass_fds=[write], stderr=subprocess.DEVNULL
        )
        os.close(write)
        number = b""
        deadline = time.monotonic() + 30
        while not number.endswith(b"\n") and time.monotonic() < deadline:
            if not select.select([read], [], [], max(0.0, deadline - time.monotonic()))[0]:
                break
            chunk = os.read(read, 16)
            if not chunk:
                break
            number += chunk
        os.close(read)
        assert number.strip().isdigit(), f"Xvfb gave no display number: {number!r}"
        self.display = ":" + number.decode().strip()
        self.manager: subprocess.Popen[bytes] | None = None
        if window_manager:
            assert shutil.which("openbox"), "openbox is missing: run `make` (scripts/setup.sh)"
            self.manager = subprocess.Popen(
                ["openbox", "--sm-disable"],
                env=self.env(),
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            self._wait_for_manager()

    def env(self) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if k not in ("WAYLAND_DISPLAY", "XAUTHORITY")}
        return env | {"DISPLAY": self.display}

    def _wait_for_manager(self) -> None:
        from Xlib import display

        connection = display.Display(self.display)
        try:
            atom = connection.intern_atom("_NET_SUPPORTING_WM_CHECK")
            for _ in range(300):
                if connection.screen().root.get_full_property(atom, 0) is not None:
                    return
                time.sleep(0.1)
            raise AssertionError("openbox did not take the display within 30 s")
        finally:
            connection.close()

    def pixels(self, title: str = "vkvol preview") -> NDArray[np.uint8]:
        """The RGB pixels of the window made with the title `title`, as the server has them."""
        from Xlib import X, display

        connection = display.Display(self.display)
        try:
            window = _find_window(connection.screen().root, title)
            assert window is not None, f"no window named {title!r} on {self.display}"
            size = window.get_geometry()
            image = window.get_image(0, 0, size.width, size.height, X.ZPixmap, 0xFFFFFFFF)
            bgrx = np.frombuffer(image.data, np.uint8).reshape(size.height, size.width, 4)
            return bgrx[..., [2, 1, 0]].copy()
        finally:
            connection.close()

    def mouse_and_keys(self, actions: list[tuple[str, Any]], title: str = "vkvol preview") -> None:
        """Real input through the XTEST extension, as a user's mouse and keyboard make it:
        ("move", (x, y)) within the window, ("press" | "release", button) and ("key", keysym
        name), each followed by a short pause so the window sees them as separate events."""
        from Xlib import XK, X, display
        from Xlib.ext import xtest

        connection = display.Display(self.display)
        try:
            window = _find_window(connection.screen().root, title)
            assert window is not None, f"no window named {title!r} on {self.display}"
            origin = window.translate_coords(connection.screen().root, 0, 0)
            for action, value in actions:
                if action == "move":
                    x, y = value
                    xtest.fake_input(connection, X.MotionNotify, x=x - origin.x, y=y - origin.y)
                elif action in ("press", "release"):
                    event = X.ButtonPress if action == "press" else X.ButtonRelease
                    xtest.fake_input(connection, event, value)
                else:
                    code = connection.keysym_to_keycode(XK.string_to_keysym(value))
                    xtest.fake_input(connection, X.KeyPress, code)
                    xtest.fake_input(connection, X.KeyRelease, code)
                connection.sync()
                time.sleep(0.05)
        finally:
            connection.close()

    def close(self) -> None:
        for process in (self.manager, self.server):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()


def _find_window(window: Any, title: str) -> Any:
    """The first window under `window` (itself included) whose WM_CLASS is `title`: GLFW sets it
    from the title the window was made with, and it stays when the title changes (the title of
    a message with UTF-8 is not a STRING property python-xlib reads as a name)."""
    if title in (window.get_wm_class() or ()):
        return window
    for child in window.query_tree().children:
        if (found := _find_window(child, title)) is not None:
            return found
    return None


@pytest.fixture
def x_server() -> Any:
    server = XServer()
    yield server
    server.close()


@pytest.fixture
def managed_x_server() -> Any:
    server = XServer(window_manager=True)
    yield server
    server.close()


class Preview:
    """vkvol-preview under xvfb-run, or on the display of an XServer, its stdout read as JSON
    events on a thread."""

    def __init__(self, job: Path, *args: str, x: XServer | None = None) -> None:
        if x is None:
            assert shutil.which("xvfb-run"), "xvfb-run is missing: run `make` (scripts/setup.sh)"
            command = ["xvfb-run", "-a", "-s", "-screen 0 800x600x24"]
        else:
            command = []
        command += [str(preview_path()), str(job)]
        self.process = subprocess.Popen(
            [*command, "--validation", *args],
            env=None if x is None else x.env(),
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


# The colour stb_easy_font's text is drawn in over an error (presenter.cpp), as sRGB codes.
ERROR_TEXT = (255, 110, 110)


def text_pixels(rgb: NDArray[np.uint8]) -> int:
    return int(np.all(rgb == np.array(ERROR_TEXT, np.uint8), axis=-1).sum())


def shown_within(x: XServer, check: Any, seconds: float = 10.0) -> NDArray[np.uint8]:
    """The window's pixels once `check` holds of them (the X server shows a present soon after
    it is queued, not at once, and a window being mapped again cannot be read for a moment)."""
    from Xlib.error import BadMatch, BadWindow

    deadline = time.monotonic() + seconds
    while True:
        try:
            rgb = x.pixels()
        except (BadMatch, BadWindow):  # a window being mapped, or the manager's coming or going
            if time.monotonic() > deadline:
                raise
        else:
            if check(rgb) or time.monotonic() > deadline:
                return rgb
        time.sleep(0.1)


def test_an_error_is_drawn_over_the_last_good_frame_until_a_reload_succeeds(
    job: Path, x_server: XServer
) -> None:
    preview = Preview(job, "--window", "320", "--window-height", "240", x=x_server)
    try:
        preview.wait_for("frame")
        good = shown_within(x_server, lambda rgb: rgb.max() > 0)
        assert good.shape == (240, 320, 3) and good.max() > 0, "the fireball is not on screen"
        assert text_pixels(good) == 0

        def broken(data: dict[str, Any]) -> None:
            data["images"][0]["volume"]["density"] = "thick"

        preview.send(cmd="reload", job=str(edited(job, "broken.json", broken)))
        error = preview.wait_for("error")
        assert error["shown"], error
        shown = shown_within(x_server, lambda rgb: text_pixels(rgb) > 100)
        assert text_pixels(shown) > 100, "the error's text is not in the window"
        rows = np.flatnonzero(np.any(shown != good, axis=(1, 2)))
        assert rows.size and rows.max() < 240 - 48, "the message hides the whole frame"
        below = rows.max() + 1  # under the message: the last good frame, as it was
        assert np.array_equal(shown[below:], good[below:])

        start = len(preview.seen)
        preview.send(cmd="orbit", dx=40, dy=0)  # the last good scene renders on under the message
        preview.send(cmd="frames", count=1)
        preview.wait_for("frames_done")
        frames = preview.frames_since(start)
        assert frames and all(f["error_shown"] for f in frames)
        assert text_pixels(shown_within(x_server, lambda rgb: text_pixels(rgb) > 100)) > 100

        # What stb_easy_font has no glyph for (a tab, UTF-8, a carriage return) is drawn too.
        preview.send(cmd="error", message="naïve.toml:3:\tdensité\r\n\u2192 expected a number\n")
        assert preview.wait_for("error")["shown"]
        assert text_pixels(shown_within(x_server, lambda rgb: text_pixels(rgb) > 100)) > 100

        preview.send(cmd="orbit", dx=-40, dy=0)
        preview.send(cmd="reload", job=str(job))
        preview.wait_for("reloaded")
        start = len(preview.seen)
        preview.send(cmd="frames", count=1)
        preview.wait_for("frames_done")
        frames = preview.frames_since(start)
        assert frames and not any(f["error_shown"] for f in frames)
        fixed = shown_within(x_server, lambda rgb: text_pixels(rgb) == 0)
        assert text_pixels(fixed) == 0, "the message stays after the scene was fixed"
        preview.send(cmd="quit")
        assert preview.wait_for("quit")["validation_messages"] == 0
    finally:
        preview.kill()


def test_a_minimised_window_renders_nothing_and_is_shown_again_on_restore(
    job: Path, managed_x_server: XServer
) -> None:
    """Under a window manager: minimised, the window lets its swapchain go and renders no frame
    (a reload meanwhile still loads); restored, it makes a new swapchain and shows the scene."""
    preview = Preview(job, x=managed_x_server)
    try:
        assert preview.wait_for("swapchain")["count"] == 1
        preview.wait_for("frame")
        preview.send(cmd="iconify")
        preview.wait_for("iconified")
        start = len(preview.seen)
        preview.send(cmd="frames", count=2)

        def denser(data: dict[str, Any]) -> None:
            data["images"][0]["volume"]["density"] *= 2

        preview.send(cmd="reload", job=str(edited(job, "denser.json", denser)))
        preview.wait_for("reloaded")
        time.sleep(1.0)  # time to render, were it to
        preview.send(cmd="restore")
        preview.wait_for("restored")
        minimised = [e["event"] for e in preview.seen[start:]]
        assert "frame" not in minimised[: minimised.index("restored")], (
            "a minimised window rendered"
        )
        again = preview.wait_for("swapchain")
        assert (again["count"], again["width"], again["height"]) == (2, 96, 64)
        preview.wait_for("frames_done")
        frames = preview.frames_since(start)
        assert len(frames) >= 2 and all(f["presented"] for f in frames)
        assert shown_within(managed_x_server, lambda rgb: rgb.max() > 0).max() > 0
        preview.send(cmd="quit")
        done = preview.wait_for("quit")
        assert done["validation_messages"] == 0 and done["swapchains"] == 2
    finally:
        preview.kill()


def test_the_mouse_and_keys_of_a_real_x_server_move_the_camera_and_change_the_scene(
    job: Path, x_server: XServer
) -> None:
    """Input as the X server delivers it (XTEST), not the stdin commands: a left drag orbits,
    the wheel zooms, `=` doubles the steps and `]` raises the density, and `s` takes a
    screenshot whose values show all four."""
    original = json.loads(job.read_text(encoding="utf-8"))["images"][0]
    preview = Preview(job, "--window", "240", "--window-height", "160", x=x_server)
    try:
        preview.wait_for("frame")
        start = len(preview.seen)
        drag = [("move", (60 + 10 * i, 80)) for i in range(1, 8)]
        x_server.mouse_and_keys(
            [("move", (60, 80)), ("press", 1), *drag, ("release", 1), ("press", 4)]
            + [("release", 4), ("key", "equal"), ("key", "bracketright"), ("key", "s")]
        )
        shot = preview.wait_for("screenshot")
        assert preview.frames_since(start), "the input rendered no frame"
        values = shot["values"]
        camera = original["camera"]
        assert values["camera"]["target"] == camera["target"]  # an orbit and a zoom: no pan
        assert values["camera"]["eye"] != camera["eye"]
        offset = np.subtract(values["camera"]["eye"], camera["target"])
        was = np.subtract(camera["eye"], camera["target"])
        assert np.linalg.norm(offset) == pytest.approx(0.9 * np.linalg.norm(was), rel=1e-6)
        # The drag of 70 pixels turns the eye about the target by 0.7 rad (0.01 a pixel).
        cosine = np.dot(offset, was) / (np.linalg.norm(offset) * np.linalg.norm(was))
        assert np.arccos(np.clip(cosine, -1, 1)) == pytest.approx(0.7, abs=0.02)
        assert values["render"]["steps"] == 2 * original["render"]["steps"]
        assert values["volume"]["density"] == pytest.approx(1.25 * original["volume"]["density"])
        preview.send(cmd="quit")
        assert preview.wait_for("quit")["validation_messages"] == 0
    finally:
        preview.kill()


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


def test_without_a_vulkan_driver_it_says_so(job: Path, tmp_path: Path) -> None:
    """A display but no Vulkan driver the loader can use: exit 3, naming what is missing."""
    env = os.environ | {"VK_DRIVER_FILES": str(tmp_path / "no-such-icd.json")}
    env.pop("VK_ICD_FILENAMES", None)
    command = ["xvfb-run", "-a", "-s", "-screen 0 800x600x24", str(preview_path()), str(job)]
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=WAIT_S)
    assert done.returncode == 3, done.stderr
    assert "no Vulkan driver" in done.stderr and "mesa-vulkan-drivers" in done.stderr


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
