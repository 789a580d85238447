"""The service's deployments for its tests: `service` runs each test that takes it in both
modes, embedded (SQLite, in-process workers) and redis (PostgreSQL, Redis, `vkvol worker`
processes), the one conformance suite of the API."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from support.service import Deployment, Postgres, Redis, deployment

MODES = ["embedded", "redis"]


@pytest.fixture
def redis(tmp_path: Path) -> Iterator[Redis]:
    server = Redis(tmp_path)
    try:
        yield server
    finally:
        server.stop()


Deploy = Callable[..., Deployment]


@pytest.fixture
def deploy(
    request: pytest.FixtureRequest, runner: Path, tmp_path: Path, postgres: Postgres
) -> Iterator[Deploy]:
    """`deploy(mode, **options)`: a deployment in a fresh folder (and, in the redis mode, a
    fresh database and Redis), stopped when the test ends."""
    stack: list[object] = []

    def make(mode: str, **options: object) -> Deployment:
        folder = tmp_path / f"{mode}{len(stack)}"
        folder.mkdir()
        if mode == "redis":
            broker = Redis(folder)
            stack.append(broker)
            options = {"database": postgres.database(), "broker": broker.url, **options}
        context = deployment(mode, folder, runner, **options)
        service = context.__enter__()
        stack.append(context)
        return service

    try:
        yield make
    finally:
        for item in reversed(stack):
            if isinstance(item, Redis):
                item.stop()
            else:
                item.__exit__(None, None, None)  # type: ignore[attr-defined]


@pytest.fixture(params=MODES)
def mode(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture
def service(deploy: Deploy, mode: str) -> Deployment:
    """The service in each mode, one worker, a bearer token."""
    return deploy(mode)
