"""The render-job service as real processes, for the tests: `vkvol serve`, `vkvol worker`, and
the servers its Redis mode needs, Debian's redis-server and a throwaway PostgreSQL cluster.

A `Deployment` is one mode of the service: "embedded" (`vkvol serve` with SQLite and its
in-process workers) or "redis" (`vkvol serve --broker --database` and `vkvol worker`
processes, PostgreSQL and Redis). Every process is its own session (process group), so a test
can kill one with everything it started (its runners)."""

from __future__ import annotations

import contextlib
import os
import pwd
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import httpx

from .paths import REPO_ROOT, SCENES

__all__ = ["Deployment", "Postgres", "Redis", "Server", "free_port", "wait_for"]

TOKEN = "a-token-of-sixteen-or-more"
POSTGRES_BIN = Path("/usr/lib/postgresql/15/bin")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _wait_until(ready: object, process: subprocess.Popen[str], what: str, log: Path) -> None:
    deadline = time.monotonic() + 30
    while not ready():  # type: ignore[operator]
        if process.poll() is not None or time.monotonic() > deadline:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()
            raise AssertionError(f"{what} did not start: {log.read_text()}")
        time.sleep(0.05)


def _stop(process: subprocess.Popen[str], signal_number: int = signal.SIGTERM) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal_number)  # the process and every runner it started
    try:
        process.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()


class Redis:
    """A redis-server of its own on a free port, in memory only."""

    def __init__(self, folder: Path) -> None:
        self.port = free_port()
        self.url = f"redis://127.0.0.1:{self.port}/0"
        log = folder / "redis.log"
        self.process = subprocess.Popen(
            ["redis-server", "--port", str(self.port), "--bind", "127.0.0.1", "--save", "",
             "--appendonly", "no", "--dir", str(folder), "--logfile", str(log)],
            text=True, start_new_session=True,
        )  # fmt: skip
        log.touch()

        def ready() -> bool:
            with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", self.port)):
                return True
            return False

        _wait_until(ready, self.process, "redis-server", log)

    def stop(self) -> None:
        _stop(self.process)


class Postgres:
    """A throwaway PostgreSQL cluster (initdb refuses to run as root: as root it belongs to
    `nobody`); `database()` makes a fresh, empty database in it."""

    def __init__(self) -> None:
        self.folder = Path(tempfile.mkdtemp(prefix="vkvol-pg-"))
        self.port = free_port()
        self._as: list[str] = []
        if os.getuid() == 0:
            os.chown(self.folder, pwd.getpwnam("nobody").pw_uid, -1)
            self._as = ["runuser", "-u", "nobody", "--"]
        data = self.folder / "data"
        self._run(POSTGRES_BIN / "initdb", "-D", data, "-U", "vkvol", "--auth=trust",
                  "-E", "UTF8", "--no-sync")  # fmt: skip
        # fsync off: the tests kill the service's processes, never the database's machine.
        self._run(POSTGRES_BIN / "pg_ctl", "-D", data, "-l", self.folder / "log", "-w", "-o",
                  f"-p {self.port} -k {self.folder} -c listen_addresses=127.0.0.1 "
                  "-c fsync=off -c max_connections=200", "start")  # fmt: skip
        self._count = 0

    def _run(self, *command: object) -> None:
        done = subprocess.run([*self._as, *map(str, command)], capture_output=True, text=True,
                              cwd=self.folder)  # fmt: skip
        if done.returncode != 0:
            raise AssertionError(f"{command[0]} failed: {done.stdout}{done.stderr}")

    def database(self) -> str:
        self._count += 1
        name = f"vkvol{self._count}"
        self._run(POSTGRES_BIN / "createdb", "-h", "127.0.0.1", "-p", self.port, "-U", "vkvol",
                  name)  # fmt: skip
        return f"postgresql+psycopg://vkvol@127.0.0.1:{self.port}/{name}"

    def stop(self) -> None:
        with contextlib.suppress(AssertionError):
            self._run(POSTGRES_BIN / "pg_ctl", "-D", self.folder / "data", "-m", "immediate",
                      "stop")  # fmt: skip
        shutil.rmtree(self.folder, ignore_errors=True)


class Server:
    """`vkvol serve` as a process, at `url`."""

    def __init__(self, url: str, process: subprocess.Popen[str]) -> None:
        self.url, self.process = url, process

    def client(self, token: str | None = TOKEN) -> httpx.Client:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=30)


class Deployment:
    """The service in one `mode`, its data in `folder`: the API (`self.api`) and, in the redis
    mode, `workers` worker processes."""

    def __init__(
        self,
        mode: str,
        folder: Path,
        runner: Path,
        *,
        token: str | None = TOKEN,
        lease_s: float = 30.0,
        workers: int = 1,
        database: str | None = None,
        broker: str | None = None,
        env: dict[str, str] | None = None,
    ) -> None:
        assert mode in ("embedded", "redis")
        self.mode, self.folder, self.runner, self.token = mode, folder, runner, token
        self.data = folder / "data"
        self.log = folder / "service.log"
        self.database, self.broker = database, broker
        if mode == "redis":
            assert database and broker, "the redis mode needs PostgreSQL and Redis"
        self.env = {**os.environ, "VKVOL_RUNNER": str(runner),
                    "VKVOL_SERVICE_LEASE_S": str(lease_s), **(env or {})}  # fmt: skip
        self.env.pop("VKVOL_SERVICE_TOKEN", None)
        if token:
            (folder / "token").write_text(token)
        self.workers: list[subprocess.Popen[str]] = []
        self.api = self.start_api()
        if mode == "redis":
            for _ in range(workers):
                self.start_worker()

    def _common(self) -> list[str]:
        if self.mode == "embedded":
            return []
        assert self.database and self.broker
        return ["--database", self.database, "--broker", self.broker]

    def _spawn(self, *args: str) -> subprocess.Popen[str]:
        with self.log.open("a") as out:
            return subprocess.Popen(
                [sys.executable, "-m", "vkvol", *args], cwd=REPO_ROOT, env=self.env, text=True,
                stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
            )  # fmt: skip

    def start_api(self, *extra: str) -> Server:
        """Start (or start again, on the same data) the API."""
        port = free_port()
        args = ["serve", "--port", str(port), "--data", str(self.data), "--scene-root",
                str(SCENES), *self._common(), *extra]  # fmt: skip
        if self.token:
            args += ["--token-file", str(self.folder / "token")]
        process = self._spawn(*args)
        url = f"http://127.0.0.1:{port}"

        def ready() -> bool:
            with contextlib.suppress(httpx.TransportError):
                return httpx.get(f"{url}/v1/health", timeout=1).status_code == 200
            return False

        _wait_until(ready, process, "vkvol serve", self.log)
        self.api = Server(url, process)
        return self.api

    def start_worker(self) -> subprocess.Popen[str]:
        """Start one more `vkvol worker` (the redis mode)."""
        process = self._spawn("worker", "--data", str(self.data), *self._common())
        self.workers.append(process)
        return process

    def kill_api(self, signal_number: int = signal.SIGKILL) -> None:
        _stop(self.api.process, signal_number)

    def kill_worker(
        self, worker: subprocess.Popen[str], signal_number: int = signal.SIGKILL
    ) -> None:
        _stop(worker, signal_number)
        self.workers.remove(worker)

    def client(self, token: str | None = None) -> httpx.Client:
        return self.api.client(token or self.token)

    def stop(self) -> None:
        for worker in list(self.workers):
            self.kill_worker(worker, signal.SIGTERM)
        _stop(self.api.process)


@contextlib.contextmanager
def deployment(mode: str, folder: Path, runner: Path, **options: object) -> Iterator[Deployment]:
    service = Deployment(mode, folder, runner, **options)  # type: ignore[arg-type]
    try:
        yield service
    finally:
        service.stop()


def wait_for(client: httpx.Client, job_id: str, seconds: float = 90) -> dict:
    """The job once it is completed, failed or canceled."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        job = client.get(f"/v1/jobs/{job_id}").json()
        if job["state"] in ("completed", "failed", "canceled"):
            return job
        time.sleep(0.2)
    raise AssertionError(f"job {job_id} did not finish in {seconds} s")
