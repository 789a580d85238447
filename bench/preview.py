"""How soon `vkvol preview` shows a saved file: the time from the command to its first frame, and
from a save of the scene TOML, or of a user GLSL volume function, to the window's `reloaded`
event and to the first frame of the reloaded scene. Under xvfb-run on the default device
(lavapipe), with the default caches (a first run compiles the shaders once; later ones hit).

    .venv/bin/python bench/preview.py [--saves 9] [--size 256] [--out DIR]

Writes DIR/preview.md. Not a test: a save is picked up by polling modification times every
0.2 s (pipeline/vkvol/cli/preview.py), so the figures spread over that window.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import random
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
VKVOL = ROOT / ".venv" / "bin" / "vkvol"
WAIT_S = 120
POLL_S = 0.2  # vkvol preview's poll of modification times (pipeline/vkvol/cli/preview.py)


def comment(text: str, n: int) -> str:
    """A save that changes only a comment (TOML or GLSL): the scene is staged again and the
    window reloads it, but the shader's SPIR-V comes from the cache."""
    mark = "#" if text.lstrip().startswith("#") or "[image]" in text else "//"
    return f"{text}\n{mark} saved {n}\n"


def new_code(text: str, n: int) -> str:
    """A save of the user function that changes its code (the floor of the sphere's width), so
    glslang and the pipeline compile run again; the image is the same."""
    assert "1e-4" in text
    return text.replace("1e-4", f"{n + 1}e-5")


class Window:
    """`vkvol preview` under xvfb-run, its events read on a thread with their arrival times."""

    def __init__(self, scene: Path, size: int, out: Path) -> None:
        command = ["xvfb-run", "-a", "-s", "-screen 0 800x600x24", str(VKVOL), "preview"]
        command += [str(scene), "--out", str(out)]
        command += ["--set", f"image.width={size}", "--set", f"image.height={size}"]
        self.started = time.perf_counter()
        self.process = subprocess.Popen(
            command,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            start_new_session=True,
        )
        self.events: queue.Queue[tuple[float, dict[str, Any]] | None] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.events.put((time.perf_counter(), json.loads(line)))
        self.events.put(None)

    def wait_for(self, name: str) -> tuple[float, dict[str, Any]]:
        while True:
            item = self.events.get(timeout=WAIT_S)
            if item is None:
                raise SystemExit(f"bench/preview.py: the window ended before a {name} event")
            if item[1]["event"] == "error":
                raise SystemExit(f"bench/preview.py: the window says {item[1]['message']}")
            if item[1]["event"] == name:
                return item

    def kill(self) -> None:
        """Ends xvfb-run, its X server and the window, if still running (a failed run)."""
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()

    def quit(self) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(json.dumps({"cmd": "quit"}) + "\n")
        self.process.stdin.close()
        self.process.wait(timeout=WAIT_S)


def saves(
    window: Window, path: Path, count: int, edit: Callable[[str, int], str]
) -> tuple[list[float], list[float]]:
    """Saves `path` `count` times, the n-th time as `edit(text, n)` makes it, each after the
    last reload has shown its frame: the seconds to `reloaded` and to that frame."""
    reloaded, framed = [], []
    phase = random.Random(20261224)
    text = path.read_text(encoding="utf-8")
    for n in range(count):
        # The window idle again; the save falls anywhere within the watcher's poll (a fixed
        # pause would save at the same phase of it every time).
        time.sleep(0.5 + phase.uniform(0, POLL_S))
        saved = time.perf_counter()
        path.write_text(edit(text, n), encoding="utf-8")
        stamp = time.time_ns() + n  # distinct even on a coarse clock
        os.utime(path, ns=(stamp, stamp))
        at, _ = window.wait_for("reloaded")
        shown, _ = window.wait_for("frame")
        reloaded.append(at - saved)
        framed.append(shown - saved)
    return reloaded, framed


def row(name: str, values: list[float]) -> str:
    ms = sorted(v * 1e3 for v in values)
    return f"| {name} | {len(ms)} | {statistics.median(ms):.0f} | {ms[0]:.0f} | {ms[-1]:.0f} |"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--saves", type=int, default=9)
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out")
    args = parser.parse_args()
    if shutil.which("xvfb-run") is None:
        raise SystemExit("bench/preview.py: xvfb-run is missing (run make)")
    lines = [
        f"# vkvol preview: a save to the frame it makes ({args.size}x{args.size}, lavapipe)",
        "",
        "| what | n | median ms | min ms | max ms |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    with tempfile.TemporaryDirectory(prefix="vkvol-bench-preview-") as tmp:
        work = Path(tmp)
        shutil.copy(ROOT / "scenes" / "fireball.toml", work / "fireball.toml")
        shutil.copy(ROOT / "scenes" / "user-volume.toml", work / "user-volume.toml")
        shutil.copytree(ROOT / "scenes" / "user", work / "user")
        glsl = work / "user" / "soft_sphere.glsl"
        cases = [
            (work / "fireball.toml", work / "fireball.toml", comment, "a comment"),
            (work / "user-volume.toml", glsl, comment, "a comment"),
            (work / "user-volume.toml", glsl, new_code, "its code"),
        ]
        for run, (scene, saved, edit, how) in enumerate(cases, 1):
            window = Window(scene, args.size, work / f"out-{scene.stem}-{edit.__name__}")
            try:
                first, _ = window.wait_for("frame")
                reloaded, framed = saves(window, saved, args.saves, edit)
                window.quit()
            finally:
                window.kill()
            what = f"`{saved.name}` ({how} changed)"
            lines.append(
                row(
                    f"`vkvol preview {scene.name}` to its first frame (run {run})",
                    [first - window.started],
                )
            )
            lines.append(row(f"save of {what} to `reloaded`", reloaded))
            lines.append(row(f"save of {what} to the reloaded scene's frame", framed))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "preview.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
