"""`vkvol serve` as a real process (uvicorn, SQLite, its embedded worker on lavapipe) driven over
HTTP: a job submitted as TOML renders and its artifact downloads with an ETag; a retried
submission with its Idempotency-Key is the same job; bad input is a 4xx naming the field or the
limit; a token, when configured, is required; binding beyond loopback without one is refused."""

from __future__ import annotations

import contextlib
import hashlib
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from support.paths import REPO_ROOT, SCENES
from support.runner import run_cli
from vkvol.files import read_rgba

TOKEN = "a-token-of-sixteen-or-more"


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class Server:
    def __init__(self, url: str, process: subprocess.Popen[str]) -> None:
        self.url, self.process = url, process

    def client(self, token: str | None = TOKEN) -> httpx.Client:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=30)


@pytest.fixture
def server(runner: Path, tmp_path: Path) -> Iterator[Server]:
    port = free_port()
    (tmp_path / "token").write_text(TOKEN)
    log = (tmp_path / "server.log").open("w")
    process = subprocess.Popen(
        [sys.executable, "-m", "vkvol", "serve", "--port", str(port), "--data",
         str(tmp_path / "data"), "--scene-root", str(SCENES), "--token-file",
         str(tmp_path / "token")],
        cwd=REPO_ROOT, env={**os.environ, "VKVOL_RUNNER": str(runner)}, text=True,
        stdout=log, stderr=subprocess.STDOUT,
    )  # fmt: skip
    log.close()
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 30
    while True:
        try:
            if httpx.get(f"{url}/v1/health", timeout=1).status_code == 200:
                break
        except httpx.TransportError:
            pass
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            process.wait()
            raise AssertionError(
                f"vkvol serve did not start: {(tmp_path / 'server.log').read_text()}"
            )
        time.sleep(0.1)
    try:
        yield Server(url, process)
    finally:
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def wait_for(client: httpx.Client, job_id: str, seconds: float = 90) -> dict:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        job = client.get(f"/v1/jobs/{job_id}").json()
        if job["state"] in ("completed", "failed", "canceled"):
            return job
        time.sleep(0.2)
    raise AssertionError(f"job {job_id} did not finish in {seconds} s")


def test_a_job_renders_and_its_artifact_downloads_with_an_etag(server: Server) -> None:
    scene = (SCENES / "homogeneous-box.toml").read_text()
    request = {"scene_toml": scene, "set": ["image.width=32", "image.height=32"],
               "sweep": {"volume.density": [1.0, 2.0]}}  # fmt: skip
    with server.client() as client:
        made = client.post("/v1/jobs", json=request, headers={"Idempotency-Key": "ci-42"})
        assert made.status_code == 201, made.text
        job = made.json()
        assert job["state"] in ("queued", "active") and len(job["tasks"]) == 2
        again = client.post("/v1/jobs", json=request, headers={"Idempotency-Key": "ci-42"})
        assert again.status_code == 200 and again.json()["id"] == job["id"]
        other = client.post("/v1/jobs", json={**request, "priority": 3},
                            headers={"Idempotency-Key": "ci-42"})  # fmt: skip
        assert other.status_code == 409 and "ci-42" in other.json()["detail"]
        done = wait_for(client, job["id"])
        assert done["state"] == "completed", done
        digest = done["tasks"][0]["result"]["images"][0]["exr"]
        artifact = client.get(f"/v1/artifacts/{digest}.exr")
        assert artifact.status_code == 200 and artifact.content[:4] == b"v/1\x01"
        assert artifact.headers["etag"] == f'"{digest}"'
        cached = client.get(f"/v1/artifacts/{digest}.exr", headers={"If-None-Match": f'"{digest}"'})
        assert cached.status_code == 304
        listed = client.get("/v1/jobs", params={"state": "completed"}).json()
        assert [j["id"] for j in listed] == [job["id"]]
        assert client.get("/v1/openapi.json").json()["info"]["title"] == "vkvol render jobs"


def test_bad_input_is_a_4xx_naming_the_field_or_the_limit(server: Server) -> None:
    with server.client() as client:
        bad_key = client.post("/v1/jobs", json={"scene_file": str(SCENES / "fireball.toml"),
                                                "set": ["render.stepz=3"]})  # fmt: skip
        assert bad_key.status_code == 422
        detail = bad_key.json()["detail"]
        assert detail["field"] == "scene" and "render.stepz" in " ".join(detail["problems"])
        both = client.post("/v1/jobs", json={"scene_toml": "", "scene_file": "x.toml"})
        assert both.status_code == 422 and "exactly one of scene_toml and scene_file" in both.text
        outside = client.post("/v1/jobs", json={"scene_file": "/etc/passwd"})
        assert outside.status_code == 403 and "not below a scene root" in outside.text
        huge = client.post("/v1/jobs", content=b"x" * (2 << 20),
                           headers={"Content-Type": "application/json"})  # fmt: skip
        assert huge.status_code == 413 and "MAX_REQUEST_BYTES" in huge.text
        state = client.get("/v1/jobs", params={"state": "running"})
        assert state.status_code == 422 and "'running' is not one of" in state.text
        assert client.get("/v1/jobs/nope").status_code == 404
        assert client.get(f"/v1/artifacts/{'0' * 64}.exr").status_code == 404
    with server.client(token=None) as anonymous:
        assert anonymous.get("/v1/jobs").status_code == 401
        assert anonymous.get("/v1/health").status_code == 200
    with server.client(token="wrong-token-wrong-token") as wrong:
        assert wrong.get("/v1/jobs").status_code == 401


def test_binding_beyond_loopback_needs_a_token(runner: Path, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "VKVOL_SERVICE_TOKEN"}
    done = run_cli("serve", "--host", "0.0.0.0", "--data", tmp_path, runner=runner, env=env)
    assert done.returncode == 2, done.describe()
    assert "--host 0.0.0.0: binding beyond loopback needs a bearer token" in done.stderr


def start_server(runner: Path, data: Path, port: int, log: Path, lease_s: float) -> Server:
    env = {**os.environ, "VKVOL_RUNNER": str(runner), "VKVOL_SERVICE_LEASE_S": str(lease_s)}
    env.pop("VKVOL_SERVICE_TOKEN", None)
    with log.open("a") as out:
        process = subprocess.Popen(
            [sys.executable, "-m", "vkvol", "serve", "--port", str(port), "--data", str(data),
             "--scene-root", str(SCENES)],
            cwd=REPO_ROOT, env=env, text=True, stdout=out, stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 30
    while True:
        try:
            if httpx.get(f"{url}/v1/health", timeout=1).status_code == 200:
                return Server(url, process)
        except httpx.TransportError:
            pass
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            process.wait()
            raise AssertionError(f"vkvol serve did not start: {log.read_text()}")
        time.sleep(0.1)


def stop_server(server: Server, signal_number: int = signal.SIGTERM) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(server.process.pid, signal_number)  # the server and any runner it started
    server.process.wait(timeout=30)


def test_the_api_killed_mid_sweep_and_restarted_loses_nothing(runner: Path, tmp_path: Path) -> None:
    """kill -9 of the whole service (the API, its worker and its runner) while a sweep renders;
    restarted on the same data, it completes every point once, each EXR the same bytes as an
    undisturbed run's."""
    request = {"scene_file": str(SCENES / "fireball.toml"),
               "set": ["image.width=96", "image.height=96"],
               "sweep": {"render.steps": [24, 32, 40, 48, 56, 64]}}  # fmt: skip
    data, log = tmp_path / "data", tmp_path / "server.log"
    server = start_server(runner, data, free_port(), log, lease_s=2.0)
    try:
        with server.client(token=None) as client:
            job = client.post("/v1/jobs", json=request).json()
            deadline = time.monotonic() + 60
            while True:
                tasks = client.get(f"/v1/jobs/{job['id']}").json()["tasks"]
                states = [t["state"] for t in tasks]
                if "completed" in states and "active" in states:
                    break
                assert time.monotonic() < deadline, states
                time.sleep(0.05)
    finally:
        stop_server(server, signal.SIGKILL)
    server = start_server(runner, data, free_port(), log, lease_s=2.0)
    try:
        with server.client(token=None) as client:
            done = wait_for(client, job["id"], seconds=120)
    finally:
        stop_server(server)
    assert done["state"] == "completed", done
    assert [t["state"] for t in done["tasks"]] == ["completed"] * 6
    # The task cut short ran again (attempt 2), unless it finished in the instant before the kill.
    assert sorted(t["attempt"] for t in done["tasks"])[:-1] == [1] * 5
    assert max(t["attempt"] for t in done["tasks"]) <= 2
    # An undisturbed run of the same job, in its own data folder.
    calm = start_server(runner, tmp_path / "calm", free_port(), log, lease_s=2.0)
    try:
        with calm.client(token=None) as client:
            undisturbed = wait_for(client, client.post("/v1/jobs", json=request).json()["id"],
                                   seconds=120)  # fmt: skip
    finally:
        stop_server(calm)
    for cut, clean in zip(done["tasks"], undisturbed["tasks"], strict=True):
        (first,), (second,) = cut["result"]["images"], clean["result"]["images"]
        assert first["exr"] == second["exr"]  # the same digest: the same bytes
        digest = first["exr"]
        stored = data / "artifacts" / digest[:2] / f"{digest}.exr"
        assert hashlib.sha256(stored.read_bytes()).hexdigest() == digest


def test_the_client_is_one_line_of_a_build_step(
    server: Server, runner: Path, tmp_path: Path
) -> None:
    (tmp_path / "token").write_text(TOKEN)
    common = ["--server", server.url, "--token-file", tmp_path / "token"]
    out = tmp_path / "images"
    done = run_cli("submit", SCENES / "homogeneous-box.toml", *common, "--set",
                   "image.width=32", "--set", "image.height=32", "--param",
                   "volume.density=1.0,2.0", "--wait", "--download", out,
                   runner=runner)  # fmt: skip
    assert done.returncode == 0, done.describe()
    assert "completed" in done.stdout
    assert sorted(p.name for p in out.iterdir()) == [
        "homogeneous-box-0000.exr", "homogeneous-box-0000.png",
        "homogeneous-box-0001.exr", "homogeneous-box-0001.png",
    ]  # fmt: skip
    direct = tmp_path / "direct"
    rendered = run_cli("render", SCENES / "homogeneous-box.toml", "--out", direct, "--set",
                       "image.width=32", "--set", "image.height=32", "--set",
                       "volume.density=2.0", runner=runner)  # fmt: skip
    assert rendered.returncode == 0, rendered.describe()
    assert np.array_equal(read_rgba(out / "homogeneous-box-0001.exr"),
                          read_rgba(direct / "homogeneous-box.exr"))  # fmt: skip
    listed = run_cli("jobs", *common, "--state", "completed", runner=runner)
    assert listed.returncode == 0 and "completed        2/2 done" in listed.stdout, listed.stdout
    refused = run_cli("submit", SCENES / "fireball.toml", *common, "--set", "render.stepz=3",
                      runner=runner)  # fmt: skip
    assert refused.returncode == 2, refused.describe()
    assert "the service refused the job (422): scene: " in refused.stderr
    assert "render.stepz" in refused.stderr
    missing = run_cli("cancel", "no-such-job", *common, runner=runner)
    assert missing.returncode == 2 and "404: no job no-such-job" in missing.stderr
