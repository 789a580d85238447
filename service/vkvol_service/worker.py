"""The embedded worker pool: threads that claim tasks, run them with `run_task` and requeue the
tasks of lost workers, until stopped. Workers on other machines run the same loop."""

from __future__ import annotations

import threading
import uuid
from pathlib import Path

from sqlalchemy import Engine
from sqlalchemy.orm import Session

from .artifacts import ArtifactStore
from .db import JobRow
from .store import claim, requeue_expired
from .tasks import run_task

__all__ = ["Worker"]


class Worker:
    """`threads` workers on one database and artifact store."""

    def __init__(
        self,
        engine: Engine,
        store: ArtifactStore,
        *,
        threads: int = 1,
        lease_s: float = 30.0,
        poll_s: float = 0.2,
        timeout_s: float = 600.0,
        runner: Path | None = None,
        device: str | None = None,
    ) -> None:
        self.engine, self.store = engine, store
        self.lease_s, self.poll_s, self.timeout_s = lease_s, poll_s, timeout_s
        self.runner, self.device = runner, device
        self.name = f"worker-{uuid.uuid4().hex[:8]}"
        self._stop = threading.Event()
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
            requeue_expired(self.engine)
            task = claim(self.engine, name, self.lease_s)
            if task is None:
                self._stop.wait(self.poll_s)
                continue
            with Session(self.engine) as session:
                scene_path = Path(session.get_one(JobRow, task.job_id).spec["scene_path"])
            run_task(self.engine, task, self.store, scene_path=scene_path, lease_s=self.lease_s,
                     timeout_s=self.timeout_s, runner=self.runner, device=self.device)  # fmt: skip
