"""What carries work to the workers: only task ids, the state staying in the database.

- Embedded (`Polling`): nothing is sent; the in-process workers claim from the database.
- Redis (`RedisQueue`): each queued task is a Dramatiq message holding its id on the `vkvol`
  queue. A `vkvol worker` receives it, claims the most urgent queued task in the database (that
  one, unless a job of higher priority waits; a conditional update, so no task is claimed
  twice) and runs `run_task`. A task queued again
  after a fault is sent with its backoff as the message's delay. A message can be lost (a
  process killed between its commit and its send, a Redis restart): each worker's maintenance
  announces again a queued task whose message is older than `REDISPATCH_S`, and the claim drops
  the duplicates.

Dramatiq's own retries and time limit are left out: retries are the database's (infrastructure
faults only, with backoff, up to MAX_ATTEMPTS) and the runner has its own watchdog.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import Protocol

from sqlalchemy import Engine

__all__ = ["ACTOR", "QUEUE", "REDISPATCH_S", "Polling", "Queue", "RedisQueue"]

QUEUE = "vkvol"
ACTOR = "vkvol_run_task"
# A queued task whose message is older than this is announced again.
REDISPATCH_S = 60.0
# The longest a worker waits before it asks Redis for its next message.
POLL_MS = 100


class Queue(Protocol):
    def send(self, task_ids: Sequence[int], delay_s: float = 0.0) -> None:
        """Announce these queued tasks to the workers, after `delay_s` seconds."""


class Polling:
    """The embedded mode: the workers find queued tasks in the database themselves."""

    def send(self, task_ids: Sequence[int], delay_s: float = 0.0) -> None:
        return None


def _broker(url: str) -> object:
    from dramatiq.brokers.redis import RedisBroker

    # No middleware: no Dramatiq retries, no time limit (see the module's docstring).
    broker = RedisBroker(url=url, middleware=[])
    broker.declare_queue(QUEUE)
    return broker


class RedisQueue:
    """Task ids as Dramatiq messages over Redis at `url`; `engine` records when each was sent."""

    def __init__(self, url: str, engine: Engine) -> None:
        self.url, self.engine = url, engine
        self.broker = _broker(url)

    def send(self, task_ids: Sequence[int], delay_s: float = 0.0) -> None:
        from dramatiq import Message

        from .store import mark_dispatched

        for task_id in task_ids:
            message = Message(queue_name=QUEUE, actor_name=ACTOR, args=(task_id,), kwargs={},
                              options={})  # fmt: skip
            self.broker.enqueue(message, delay=int(delay_s * 1000) or None)  # type: ignore[attr-defined]
        mark_dispatched(self.engine, task_ids)

    def pending(self) -> int:
        """How many messages wait in Redis, now or delayed."""
        client = self.broker.client  # type: ignore[attr-defined]
        return sum(int(client.hlen(f"dramatiq:{name}.msgs")) for name in (QUEUE, f"{QUEUE}.DQ"))

    def redispatch(self, task_ids: Sequence[int]) -> None:
        """Announce again queued tasks whose message is old, when Redis holds fewer messages
        than there are such tasks: a backlog that is only waiting for a worker is left alone,
        so waiting never multiplies the messages."""
        if task_ids and self.pending() < len(task_ids):
            self.send(task_ids)

    def consume(self, run: Callable[[int], None], threads: int, stop: threading.Event) -> None:
        """Run `run(task_id)` for each message on `threads` threads until `stop` is set; the
        messages being run when it is set finish first."""
        import dramatiq

        dramatiq.Actor(run, broker=self.broker, actor_name=ACTOR, queue_name=QUEUE, priority=0,
                       options={})  # type: ignore[arg-type]  # fmt: skip
        # A consumer that holds as many messages as it has threads polls Redis again after up to
        # worker_timeout ms (Dramatiq's backoff): 100 ms rather than its 1 s, which added about
        # 0.6 s between one task and the next (measured, bench/service.py).
        worker = dramatiq.Worker(self.broker, worker_threads=threads,  # type: ignore[arg-type]
                                 worker_timeout=POLL_MS)  # fmt: skip
        # Fetch no more messages than there are threads: a message waiting behind a long render
        # here is one another worker could be running.
        worker.queue_prefetch = threads
        worker.start()
        try:
            stop.wait()
        finally:
            worker.stop()
