"""`vkvol serve`: the render-job service's HTTP API (FastAPI under uvicorn). Embedded by default
(SQLite in WAL mode in --data, an in-process worker pool); with --broker the tasks go through
Redis to `vkvol worker` processes, the database at --database (PostgreSQL) and the artifacts in
--data shared with them. Binding to an address other than loopback without a bearer token is
refused."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from .common import bounded_int, error

EXIT_USAGE = 2


def add_parser(commands: Any) -> None:
    serve = commands.add_parser(
        "serve",
        help="run the render-job service (HTTP API, its database and workers)",
        description="Serve the /v1 render-job API with an embedded worker pool; the jobs, "
        "their tasks and the artifacts live in DATA (docs/service.md).",
    )
    serve.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback)")
    serve.add_argument("--port", type=bounded_int(0, 65535), default=8000)
    serve.add_argument("--data", type=Path, default=Path("service-data"), metavar="DIR",
                       help="the database and the artifacts (default ./service-data)")  # fmt: skip
    serve.add_argument("--workers", type=bounded_int(0, 64), metavar="N",
                       help="embedded worker threads (default 1; 0: the API only)")  # fmt: skip
    add_database_options(serve)
    serve.add_argument("--scene-root", type=Path, action="append", default=[], metavar="DIR",
                       help="a folder whose scene files a job may name (repeatable)")  # fmt: skip
    serve.add_argument("--token-file", type=Path, metavar="FILE",
                       help="the bearer token (else $VKVOL_SERVICE_TOKEN); needed to bind "
                       "beyond loopback")  # fmt: skip
    serve.set_defaults(run=run)


def add_database_options(command: argparse.ArgumentParser) -> None:
    command.add_argument("--database", metavar="URL",
                         help="the jobs' database (default: SQLite in DATA; "
                         "postgresql+psycopg://USER@HOST/DB for workers on many machines; "
                         "else $VKVOL_SERVICE_DATABASE_URL)")  # fmt: skip
    command.add_argument("--broker", metavar="URL",
                         help="Redis (redis://HOST:PORT/0) carrying tasks to `vkvol worker` "
                         "processes (else $VKVOL_SERVICE_BROKER_URL)")  # fmt: skip


def settings_from(args: argparse.Namespace, **fields: Any) -> Any:
    """ServiceSettings from the flags given and the environment (VKVOL_SERVICE_*), or None
    after printing what is wrong."""
    from pydantic import ValidationError
    from vkvol_service.settings import ServiceSettings

    given = {"database_url": args.database, "broker_url": args.broker, **fields}
    try:
        return ServiceSettings(**{k: v for k, v in given.items() if v is not None})
    except ValidationError as problem:
        error("; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in problem.errors()))
        return None


def run(args: argparse.Namespace) -> int:
    from vkvol_service.settings import is_loopback

    token = os.environ.get("VKVOL_SERVICE_TOKEN")
    if args.token_file is not None:
        try:
            token = args.token_file.read_text(encoding="utf-8").strip()
        except OSError as problem:
            error(f"--token-file: cannot read {args.token_file}: {problem.strerror or problem}")
            return EXIT_USAGE
    if not is_loopback(args.host) and not token:
        error(
            f"--host {args.host}: binding beyond loopback needs a bearer token "
            "(--token-file FILE or $VKVOL_SERVICE_TOKEN)"
        )
        return EXIT_USAGE
    settings = settings_from(args, host=args.host, port=args.port, data_dir=args.data,
                             workers=args.workers, scene_roots=args.scene_root,
                             token=token or None)  # fmt: skip
    if settings is None:
        return EXIT_USAGE
    if settings.broker_url and args.workers:
        error("--workers: with --broker the workers are `vkvol worker` processes")
        return EXIT_USAGE
    import uvicorn
    from vkvol_service.api import create_app

    runner = os.environ.get("VKVOL_RUNNER")
    app = create_app(settings, runner=Path(runner) if runner else None)
    # Open event streams (a browser tab) end 3 s after SIGTERM rather than holding it up.
    uvicorn.run(app, host=settings.host, port=settings.port, log_level="warning",
                timeout_graceful_shutdown=3)  # fmt: skip
    return 0
