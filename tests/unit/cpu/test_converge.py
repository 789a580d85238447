"""`vkvol.cpu.converge.converge_rays`, the fp64 reference's integrator: each ray doubled until
two doublings in a row are within the tolerance, which keeps it within the tolerance of the
limit where one doubling did not; the same image on one core or several; and an interrupted
reference resumed from its last doubling (before, it restarted from zero)."""

from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from vkvol.cpu.converge import WorkerDied, converge_rays
from vkvol.cpu.integrator import View, converge, march

Array = np.ndarray


@dataclass
class Camera:
    eye: list[float]
    target: list[float]
    up: list[float]
    fov_y_deg: float


VIEW = View(
    camera=Camera([0.3, 0.2, 3.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 40.0),
    width=24,
    height=20,
    box_min=np.array([-1.0, -1.0, -1.0]),
    box_max=np.array([1.0, 1.0, 1.0]),
    absorption=False,
    background=(0.0, 0.0, 0.0),
)
TOLERANCE = 1e-3


def wavy(p: Array) -> tuple[Array, Array]:
    """A medium that needs many steps: extinction oscillating along x and z."""
    sigma = 2.0 * (1.0 + np.sin(9.0 * p[:, 0]) * np.cos(7.0 * p[:, 2]))
    colour = np.stack([np.full(len(p), 1.0), 0.5 + 0.5 * np.sin(p[:, 1]), np.full(len(p), 0.2)], 1)
    return sigma, colour


def test_every_pixel_is_within_the_tolerance_of_the_limit() -> None:
    limit = march(VIEW, wavy, 8192)
    converged = converge_rays(VIEW, wavy, TOLERANCE, start=16, workers=1)
    assert np.max(np.abs(converged.image - limit)) <= TOLERANCE
    assert converged.change <= TOLERANCE
    # The whole-image doubling, for comparison: the same tolerance, more work.
    whole = converge(lambda steps: march(VIEW, wavy, steps), TOLERANCE, start=16)
    assert np.max(np.abs(whole.image - limit)) <= TOLERANCE


def test_a_homogeneous_medium_stops_after_two_doublings() -> None:
    """The midpoint rule is exact for a constant extinction: no change at either doubling."""

    def constant(p: Array) -> tuple[Array, Array]:
        return np.full(len(p), 1.5), np.ones((len(p), 3))

    converged = converge_rays(VIEW, constant, TOLERANCE, start=8, workers=1)
    assert converged.steps == 32
    np.testing.assert_allclose(converged.image, march(VIEW, constant, 8), rtol=1e-12)


def test_several_workers_give_the_same_image_as_one() -> None:
    one = converge_rays(VIEW, wavy, TOLERANCE, start=16, workers=1)
    two = converge_rays(VIEW, wavy, TOLERANCE, start=16, workers=2)
    np.testing.assert_array_equal(one.image, two.image)
    assert (one.steps, one.change) == (two.steps, two.change)


class Interrupted(Exception):
    pass


def test_an_interrupted_reference_resumes_at_its_last_doubling(tmp_path: Path) -> None:
    calls = {"n": 0}

    def counted(limit: int | None):
        def volume(p: Array) -> tuple[Array, Array]:
            calls["n"] += len(p)
            if limit is not None and calls["n"] > limit:
                raise Interrupted
            return wavy(p)

        return volume

    whole = converge_rays(VIEW, counted(None), TOLERANCE, start=16, workers=1)
    total = calls["n"]
    checkpoint = tmp_path / "ref.partial.npz"
    calls["n"] = 0
    with pytest.raises(Interrupted):
        converge_rays(VIEW, counted(total * 3 // 4), TOLERANCE, start=16, workers=1,
                      checkpoint=checkpoint, fingerprint="scene")  # fmt: skip
    assert checkpoint.is_file(), "the last complete doubling is kept"
    calls["n"] = 0
    resumed = converge_rays(VIEW, counted(None), TOLERANCE, start=16, workers=1,
                            checkpoint=checkpoint, fingerprint="scene")  # fmt: skip
    # Only the doubling that was cut is marched again (here 57% of a run from zero).
    assert calls["n"] < total * 2 // 3, f"resumed with {calls['n']} samples of {total}"
    np.testing.assert_array_equal(resumed.image, whole.image)
    assert not checkpoint.exists(), "removed once the image is complete"


def test_a_checkpoint_of_other_settings_is_not_used(tmp_path: Path) -> None:
    checkpoint = tmp_path / "ref.partial.npz"
    with pytest.raises(Interrupted):

        def failing(p: Array) -> tuple[Array, Array]:
            if failing.calls > 16 + 32 + 8:  # type: ignore[attr-defined]
                raise Interrupted
            failing.calls += 1  # type: ignore[attr-defined]
            return wavy(p)

        failing.calls = 0  # type: ignore[attr-defined]
        converge_rays(VIEW, failing, TOLERANCE, start=16, workers=1, checkpoint=checkpoint,
                      fingerprint="scene A")  # fmt: skip
    assert checkpoint.is_file()
    other = converge_rays(VIEW, wavy, TOLERANCE, start=16, workers=1, checkpoint=checkpoint,
                          fingerprint="scene B")  # fmt: skip
    fresh = converge_rays(VIEW, wavy, TOLERANCE, start=16, workers=1)
    np.testing.assert_array_equal(other.image, fresh.image)


def test_a_worker_that_dies_is_an_error_not_a_wait(tmp_path: Path) -> None:
    parent = os.getpid()

    def dying(p: Array) -> tuple[Array, Array]:
        if os.getpid() != parent:  # in a worker: as the out-of-memory killer would
            os.kill(os.getpid(), signal.SIGKILL)
        return wavy(p)

    checkpoint = tmp_path / "ref.partial.npz"
    with pytest.raises(WorkerDied, match="run again to resume"):
        converge_rays(VIEW, dying, TOLERANCE, start=16, workers=2, checkpoint=checkpoint,
                      fingerprint="scene")  # fmt: skip
