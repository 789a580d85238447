"""Converging a scene's fp64 march ray by ray, on every core, resumably.

Step doubling as in `integrator.converge` (the midpoint rule converges as h^2): every ray that
crosses the box is marched at `start` steps, then at twice as many, and so on. A ray whose pixel
changed by at most `tolerance` in every channel at two doublings in a row is done and keeps its
last value; only the others are marched again, so the work goes where the image needs it (rays
through thin or empty parts stop early, the densest go on). One doubling within the
tolerance is not enough for a single ray: where a ray's samples alias the noise its change can
be small by chance (the 64 x 64 fireball at tolerance 1e-3 was then 1.8e-3 from the 4096-step
limit; with two in a row 4.4e-4, the whole-image doubling 1.4e-4).

Each doubling's rays are marched in chunks by a pool of forked worker processes (forked, so that
a volume's voxels are shared rather than copied), and the state after each doubling is saved
beside the reference, so that an interrupted reference resumes at its last doubling instead of
from zero.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import multiprocessing
import os
import signal
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..files import atomic_path
from .integrator import Converged, Lighting, View, VolumeFunction, composite, march_rays, ray_chords

__all__ = ["WorkerDied", "converge_rays", "worker_count"]

Array = npt.NDArray[np.float64]
# Rays per task: large enough that numpy's per-call overhead is small, small enough that the
# last doubling's few rays still spread over the workers.
CHUNK_RAYS = 2048
CHECKPOINT_VERSION = 1


class WorkerDied(RuntimeError):
    """A worker process ended without its result (a signal, the out-of-memory killer)."""


def worker_count() -> int:
    """The cores this process may use."""
    return max(1, len(os.sched_getaffinity(0)))


@dataclass
class _Rays:
    """The rays that cross the box, packed: pixel index, direction, entry distance, chord."""

    pixel: npt.NDArray[np.int64]
    dirs: Array
    t_start: Array
    span: Array


def _crossing_rays(view: View) -> tuple[Array, _Rays]:
    eye, d, t_near, span = ray_chords(view)
    crossing = np.flatnonzero(span > 0)
    return eye, _Rays(crossing, d[crossing], t_near[crossing], span[crossing])


# The worker processes' volume function and eye, set before the pool forks.
_WORKER: dict[str, object] = {}


def _march_chunk(task: tuple[Array, Array, Array, int]) -> Array:
    dirs, t_start, span, steps = task
    volume = _WORKER["volume"]
    assert callable(volume)
    return march_rays(
        _WORKER["eye"],
        dirs,
        t_start,
        span,
        steps,
        volume,
        _WORKER["lighting"],  # type: ignore[arg-type]
    )


@contextlib.contextmanager
def _marcher(
    eye: Array, volume: VolumeFunction, lighting: Lighting | None, workers: int
) -> Iterator[object]:
    """A function (rays, steps) -> states that marches in `workers` processes (or in this one).

    The volume function is called once here before the workers fork, so that whatever it
    loads on first use (compiled noise, tables) is loaded once and inherited, not loaded by
    every worker at the same time. A worker that dies is an error (BrokenProcessPool), not a
    wait that never ends."""
    _WORKER.update(eye=eye, volume=volume, lighting=lighting)
    if workers <= 1:
        yield lambda rays, steps: march_rays(
            eye, rays.dirs, rays.t_start, rays.span, steps, volume, lighting
        )
        return
    volume(np.zeros((1, 3)))
    context = multiprocessing.get_context("fork")
    pool = concurrent.futures.ProcessPoolExecutor(
        workers, mp_context=context, initializer=_leave_interrupts_to_the_parent
    )
    try:

        def march(rays: _Rays, steps: int) -> Array:
            bounds = range(0, len(rays.span), CHUNK_RAYS)
            tasks = [
                (rays.dirs[i : i + CHUNK_RAYS], rays.t_start[i : i + CHUNK_RAYS],
                 rays.span[i : i + CHUNK_RAYS], steps)
                for i in bounds
            ]  # fmt: skip
            try:
                parts = list(pool.map(_march_chunk, tasks))
            except concurrent.futures.process.BrokenProcessPool:
                raise WorkerDied(
                    "a worker process of the fp64 reference died (killed, or out of memory); "
                    "the last complete step doubling is kept: run again to resume from it"
                ) from None
            return np.concatenate(parts) if parts else np.zeros((0, 4))

        yield march
    finally:
        # Ctrl-C (or any error) here: the chunks not begun are cancelled and the running ones
        # finish, so the pool stops in a chunk's time instead of marching the whole doubling.
        pool.shutdown(wait=True, cancel_futures=True)


def _leave_interrupts_to_the_parent() -> None:
    """A worker ignores Ctrl-C: the terminal sends SIGINT to the whole process group, and a
    worker that died of it mid-task could leave the pool's shutdown waiting for ever; the
    parent handles it and stops the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _subset(rays: _Rays, which: npt.NDArray[np.int64]) -> _Rays:
    return _Rays(rays.pixel[which], rays.dirs[which], rays.t_start[which], rays.span[which])


@dataclass
class _State:
    """After a doubling: every crossing ray's march state, the rays still to refine, each ray's
    last change, and the step count of the last doubling."""

    steps: int
    values: Array  # (N, 4) march states of the crossing rays
    active: npt.NDArray[np.int64]  # indices into the crossing rays
    change: Array  # (N,) each ray's change at its last doubling (inf before any)
    previous: Array  # (N,) and at the one before


def _load(path: Path | None, fingerprint: str, count: int) -> _State | None:
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path) as saved:
            if int(saved["version"]) != CHECKPOINT_VERSION or str(saved["fingerprint"]) != (
                fingerprint
            ):
                return None
            state = _State(
                int(saved["steps"]),
                saved["values"],
                saved["active"],
                saved["change"],
                saved["previous"],
            )
    except (OSError, ValueError, KeyError):
        return None  # damaged: start again
    return state if len(state.values) == count else None


def _save(path: Path | None, fingerprint: str, state: _State) -> None:
    if path is None:
        return
    with atomic_path(path) as temporary, open(temporary, "wb") as file:
        np.savez(
            file, version=CHECKPOINT_VERSION, fingerprint=fingerprint, steps=state.steps,
            values=state.values, active=state.active, change=state.change,
            previous=state.previous,
        )  # fmt: skip


def converge_rays(
    view: View,
    volume: VolumeFunction,
    tolerance: float,
    start: int = 64,
    max_steps: int = 4096,
    *,
    workers: int | None = None,
    checkpoint: Path | None = None,
    fingerprint: str = "",
) -> Converged:
    """The view's image, each ray doubled from `start` steps until its pixel changes by at most
    `tolerance` in every channel at two doublings in a row, or until `max_steps`. `workers`
    processes march (default: every core). With `checkpoint`, the state after each doubling is
    kept there (with `fingerprint`, which must name the scene and settings) and a later call
    resumes from it; it is removed once the image is complete. The result's `steps` is the most
    any ray took, and `change` the largest last change of any ray."""
    workers = worker_count() if workers is None else workers
    eye, rays = _crossing_rays(view)
    count = len(rays.span)
    key = f"{fingerprint}|{view.width}x{view.height}|{tolerance!r}|{start}|{max_steps}"
    with _marcher(eye, volume, view.lighting, workers) as march:
        state = _load(checkpoint, key, count)
        if state is None:
            never = np.full(count, np.inf)
            first = march(rays, start)  # type: ignore[operator]
            state = _State(start, first, np.arange(count), never, never.copy())
            _save(checkpoint, key, state)
        while len(state.active) and state.steps < max_steps:
            steps = state.steps * 2
            active = state.active
            refined = march(_subset(rays, active), steps)  # type: ignore[operator]
            pixels = rays.pixel[active]
            before = composite(view, state.values[active], pixels)
            change = np.max(np.abs(composite(view, refined, pixels) - before), axis=1)
            state.values[active] = refined
            state.previous[active] = state.change[active]
            state.change[active] = change
            done = (change <= tolerance) & (state.previous[active] <= tolerance)
            state.active = active[~done]
            state.steps = steps
            _save(checkpoint, key, state)
    marched = np.zeros((view.height * view.width, 4))  # the rays that cross nothing: T = 1
    marched[rays.pixel] = state.values
    image = composite(view, marched)
    if checkpoint is not None:
        checkpoint.unlink(missing_ok=True)
    finite = state.change[np.isfinite(state.change)]
    return Converged(
        image.reshape(view.height, view.width, 4),
        state.steps,
        float(finite.max()) if len(finite) else 0.0,
    )
