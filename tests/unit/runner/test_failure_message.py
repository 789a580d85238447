"""How a failed runner is reported: its exit code's meaning, or the signal that ended it and
what it was doing by its last event (a crash used to read only "exit code 139")."""

from __future__ import annotations

from typing import Any

from vkvol.job.manifest import CompiledEvent, ImageEvent, StartEvent
from vkvol.runner.process import failure_message, where_it_stopped


def image_event(index: int, images: int, name: str) -> ImageEvent:
    fields: dict[str, Any] = {
        "event": "image", "images": images, "name": name, "index": index, "exr": f"{name}.exr",
        "png": f"{name}.png", "width": 4, "height": 4, "gpu_ms": 1.0, "gpu_ms_runs": [1.0],
        "cpu_ms": 1.0, "samples": 1, "samples_per_second": 1.0, "invalid_samples": 0,
        "capped_rays": 0,
        "nonfinite_pixels": 0, "shader_hash": "ab", "technique": "compute",
    }  # fmt: skip
    return ImageEvent.model_validate(fields)


COMPILED = CompiledEvent(
    event="compiled", shader="9b1a", technique="compute", source="march.comp.glsl",
    defines={}, cached=False, ms=1.0,
)  # fmt: skip
START = StartEvent(event="start", images=3, device="llvmpipe", driver="Mesa")


def test_a_crash_names_its_signal_and_where_it_stopped() -> None:
    message = failure_message(139, [COMPILED, START, image_event(0, 3, "a")])
    assert message.startswith("vkvol-runner ended by SIGSEGV (exit code 139) while rendering ")
    assert "image 2 of 3, after a was written" in message
    assert "it crashed (inside the driver, often its shader compiler" in message


def test_where_it_stopped_follows_the_last_event() -> None:
    assert where_it_stopped([]) == "before it compiled anything"
    assert "after compiling compute shader 9b1a" in where_it_stopped([COMPILED])
    assert where_it_stopped([COMPILED, START]) == "while rendering the first of 3 image(s)"
    last = image_event(2, 3, "c")
    assert where_it_stopped([START, last]) == "after its last image (c) was written"


def test_a_kill_from_outside_is_not_called_a_crash() -> None:
    message = failure_message(137, [START])
    assert "ended by SIGKILL (exit code 137)" in message
    assert "crashed" not in message and "stopped from outside" in message


def test_exit_codes_say_what_they_mean() -> None:
    assert failure_message(5, []) == (
        "vkvol-runner failed with exit code 5 (the driver cut the shader's loops short)"
    )
    assert failure_message(6, []).endswith("(a render ran past --timeout)")
    assert failure_message(42, []).endswith("(an unknown failure)")
