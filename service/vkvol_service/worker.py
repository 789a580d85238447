"""The workers: threads that claim tasks and run them with `run_task`, and requeue the tasks of
lost workers.

- `Worker`, the embedded pool of `vkvol serve`: its threads claim the next queued task from the
  database.
- `QueueWorker`, a `vkvol worker` process: its threads run the tasks whose ids arrive through
  the Redis queue, and its maintenance thread requeues expired leases and announces again the
  queued tasks whose message was lost.
"""

from __future__ import annotations

import logging
import threading
import time
import uuid
from pathlib import Path

from sqlalchemy import Engine
from sqlalchemy.orm import Session

from .artifacts import ArtifactStore
from .db import JobRow
from .jobfiles import finalize, pending_jobs
from .queue import REDISPATCH_S, Queue, RedisQueue
from .store import Claim, claim, queued_tasks, requeue_expired
from .tasks import run_task

__all__ = ["QueueWorker", "Worker"]

_log = logging.getLogger(__name__)
# How long a worker thread waits after an unforeseen failure before it tries again.
FAULT_WAIT_S = 1.0


class _Runs:
    """What both kinds of worker share: how a claimed task is run."""

    def __init__(
        self,
        engine: Engine,
        store: ArtifactStore,
        *,
        lease_s: float = 30.0,
        timeout_s: float = 600.0,
        runner: Path | None = None,
        device: str | None = None,
        memory_limit: int | None = None,
    ) -> None:
        self.engine, self.store = engine, store
        self.lease_s, self.timeout_s = lease_s, timeout_s
        self.runner, self.device, self.memory_limit = runner, device, memory_limit
        self.name = f"worker-{uuid.uuid4().hex[:8]}"
        self._stop = threading.Event()

    def _finalize_pending(self) -> None:
        """The report and flipbook of completed jobs whose last worker was lost before it
        made them."""
        for job_id in pending_jobs(self.engine):
            finalize(self.engine, job_id, self.store)

    def _run(self, task: Claim, queue: Queue | None) -> str:
        with Session(self.engine) as session:
            spec = session.get_one(JobRow, task.job_id).spec
        scene_path = Path(spec["scene_path"])
        roots = None if spec.get("roots") is None else [Path(root) for root in spec["roots"]]
        return run_task(self.engine, task, self.store, scene_path=scene_path, roots=roots,
                        lease_s=self.lease_s, timeout_s=self.timeout_s, runner=self.runner,
                        device=self.device, queue=queue,
                        memory_limit=self.memory_limit)  # fmt: skip


class Worker(_Runs):
    """`threads` workers on one database and artifact store, claiming from the database."""

    def __init__(self, engine: Engine, store: ArtifactStore, *, threads: int = 1,
                 poll_s: float = 0.2, **options: object) -> None:  # fmt: skip
        super().__init__(engine, store, **options)  # type: ignore[arg-type]
        self.poll_s = poll_s
        self._threads = [
            threading.Thread(target=self._loop, args=(f"{self.name}-{i}",), daemon=True)
            for i in range(threads)
        ]

    def start(self) -> Worker:
        for thread in self._threads:
            thread.start()
        return self

    def stop(self) -> None:
        """Stop claiming; a task being rendered finishes first."""
        self._stop.set()
        for thread in self._threads:
            thread.join()

    def _loop(self, name: str) -> None:
        while not self._stop.is_set():
            try:
                requeue_expired(self.engine)
                task = claim(self.engine, name, self.lease_s)
                if task is None:
                    self._finalize_pending()
                    self._stop.wait(self.poll_s)
                    continue
                self._run(task, None)
            except Exception:  # a database restart, a full disk: logged, and the loop goes on
                _log.exception("worker %s", name)
                self._stop.wait(FAULT_WAIT_S)


class QueueWorker(_Runs):
    """A `vkvol worker`: `threads` threads running the tasks announced on `queue`."""

    def __init__(self, engine: Engine, store: ArtifactStore, queue: RedisQueue, *,
                 threads: int = 1, **options: object) -> None:  # fmt: skip
        super().__init__(engine, store, **options)  # type: ignore[arg-type]
        self.queue, self.threads = queue, threads

    def run(self, stop: threading.Event) -> None:
        """Run tasks until `stop` is set; the tasks being rendered then finish first."""
        maintenance = threading.Thread(target=self._maintain, args=(stop,), daemon=True)
        maintenance.start()
        self.queue.consume(self._message, self.threads, stop)
        maintenance.join()

    def _message(self, task_id: int) -> None:
        """A message says that task `task_id` was queued. The worker claims the most urgent
        queued task (job priority, then age), which is that one unless a more urgent one
        waits: Redis keeps the messages in the order they were sent, the database keeps the
        priorities. Each queueing sends one message and each message claims at most one task,
        so every queued task is claimed; one whose message found nothing to claim (another
        delivery of it ran first, or it was canceled) is announced again by the maintenance."""
        task = claim(self.engine, self.name, self.lease_s)
        if task is not None:
            self._run(task, self.queue)

    def _maintain(self, stop: threading.Event) -> None:
        while not stop.wait(min(self.lease_s / 3, 5.0)):
            try:
                self.queue.send(requeue_expired(self.engine))
                self.queue.redispatch(
                    queued_tasks(self.engine, dispatched_before=time.time() - REDISPATCH_S)
                )
                self._finalize_pending()
            except Exception:  # logged; the next round tries again
                _log.exception("maintenance of worker %s", self.name)
