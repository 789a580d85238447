"""`vkvol worker`: a worker process of the service's Redis mode. It takes the tasks whose ids
arrive through Redis (Dramatiq), claims each in the database with a lease, renders it with the
runner and stores the artifacts in --data (the folder the API serves them from), until it is
sent SIGTERM or SIGINT, finishing the renders it is running first."""

from __future__ import annotations

import argparse
import os
import signal
import threading
from pathlib import Path
from typing import Any

from .common import bounded_int, error
from .serve import EXIT_USAGE, add_database_options, settings_from


def add_parser(commands: Any) -> None:
    worker = commands.add_parser(
        "worker",
        help="run a worker of the render-job service (its Redis mode)",
        description="Render the service's tasks that arrive through Redis; the jobs live in "
        "the database at --database and the artifacts in DATA (docs/service.md).",
    )
    worker.add_argument("--data", type=Path, default=Path("service-data"), metavar="DIR",
                        help="the artifact store, shared with the API (default "
                        "./service-data)")  # fmt: skip
    worker.add_argument("--threads", type=bounded_int(1, 64), default=1, metavar="N",
                        help="tasks rendered at once (default 1)")  # fmt: skip
    add_database_options(worker)
    worker.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    settings = settings_from(args, data_dir=args.data)
    if settings is None:
        return EXIT_USAGE
    if not settings.broker_url:
        error("--broker: a worker takes its tasks from Redis (--broker redis://HOST:PORT/0)")
        return EXIT_USAGE
    if not settings.database_url:
        error("--database: a worker needs the service's database URL, the API's")
        return EXIT_USAGE
    from vkvol_service.artifacts import ArtifactStore
    from vkvol_service.db import open_database
    from vkvol_service.queue import RedisQueue
    from vkvol_service.worker import QueueWorker

    engine = open_database(settings.url)
    store = ArtifactStore(settings.data_dir / "artifacts")
    runner = os.environ.get("VKVOL_RUNNER")
    worker = QueueWorker(engine, store, RedisQueue(settings.broker_url, engine),
                         threads=args.threads, lease_s=settings.lease_s,
                         timeout_s=settings.timeout_s, memory_limit=settings.memory_limit,
                         runner=Path(runner) if runner else None)  # fmt: skip
    stop = threading.Event()
    for number in (signal.SIGTERM, signal.SIGINT):
        signal.signal(number, lambda *_: stop.set())
    worker.run(stop)
    return 0
