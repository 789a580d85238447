"""A job's flipbook (`vkvol_service.jobfiles`): made from its frames' EXRs, or, when a frame is
gone from the artifact store, a reason in its place instead of an error on every read of the
job."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from vkvol.files import write_rgba
from vkvol_service.jobfiles import _flipbook


def _frames(folder: Path, count: int) -> list[tuple[str, Path]]:
    frames = []
    for i in range(count):
        path = write_rgba(folder / f"f{i}.exr", np.full((6, 8, 4), 0.1 * (i + 1), np.float32))
        frames.append((f"t{i}", path))
    return frames


def test_the_frames_make_an_atlas(tmp_path: Path) -> None:
    layout = _flipbook(_frames(tmp_path, 3), tmp_path)
    assert layout["frames"] == 3 and layout["frame_width"] == 8 and layout["frame_height"] == 6
    assert (tmp_path / "flipbook.exr").is_file() and (tmp_path / "flipbook.png").is_file()


def test_a_frame_missing_from_the_store_is_a_reason_not_an_error(tmp_path: Path) -> None:
    frames = _frames(tmp_path, 3)
    frames[1][1].unlink()
    layout = _flipbook(frames, tmp_path)
    assert layout == {"none": "1 frame(s) missing from the artifact store: t1"}
    assert not (tmp_path / "flipbook.exr").exists()
