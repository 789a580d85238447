"""`vkvol serve`: the render-job service in its embedded mode (FastAPI under uvicorn, SQLite in
WAL mode in --data, an in-process worker pool). Binding to an address other than loopback
without a bearer token is refused."""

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
    serve.add_argument("--workers", type=bounded_int(0, 64), default=1, metavar="N",
                       help="worker threads (0: the API only)")  # fmt: skip
    serve.add_argument("--scene-root", type=Path, action="append", default=[], metavar="DIR",
                       help="a folder whose scene files a job may name (repeatable)")  # fmt: skip
    serve.add_argument("--token-file", type=Path, metavar="FILE",
                       help="the bearer token (else $VKVOL_SERVICE_TOKEN); needed to bind "
                       "beyond loopback")  # fmt: skip
    serve.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from pydantic import ValidationError
    from vkvol_service.settings import ServiceSettings, is_loopback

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
    try:
        settings = ServiceSettings(
            host=args.host, port=args.port, data_dir=args.data, workers=args.workers,
            scene_roots=args.scene_root, token=token or None,
        )  # fmt: skip
    except ValidationError as problem:
        error("; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in problem.errors()))
        return EXIT_USAGE
    import uvicorn
    from vkvol_service.api import create_app

    runner = os.environ.get("VKVOL_RUNNER")
    app = create_app(settings, runner=Path(runner) if runner else None)
    uvicorn.run(app, host=settings.host, port=settings.port, log_level="warning")
    return 0
