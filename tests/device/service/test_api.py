"""The service's conformance suite, run in both modes (embedded: `vkvol serve` with SQLite and
its in-process worker; redis: `vkvol serve` and `vkvol worker` processes over PostgreSQL and
Redis), real processes on lavapipe driven over HTTP: a job submitted as TOML renders and its
artifact downloads with an ETag; a retried submission with its Idempotency-Key is the same job;
bad input is a 4xx naming the field or the limit; a token, when configured, is required; a
cancel sticks; 200 concurrent submissions are all kept; kill -9 of the API or of a worker loses
nothing; binding beyond loopback without a token is refused."""

from __future__ import annotations

import hashlib
import io
import os
import signal
import time
import tomllib
from pathlib import Path

import numpy as np
from PIL import Image
from support.paths import SCENES
from support.runner import run_cli
from support.service import Deployment, wait_for
from vkvol.files import read_rgba

from .conftest import Deploy


def test_a_job_renders_and_its_artifact_downloads_with_an_etag(
    service: Deployment, tmp_path: Path
) -> None:
    scene = (SCENES / "homogeneous-box.toml").read_text()
    request = {"scene_toml": scene, "set": ["image.width=32", "image.height=32"],
               "sweep": {"volume.density": [1.0, 2.0]}}  # fmt: skip
    with service.client() as client:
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
        # The job's artifacts: each point's EXR and PNG, its report and its flipbook.
        artifacts = client.get(f"/v1/jobs/{job['id']}/artifacts").json()
        assert sorted(a["name"] for a in artifacts) == [
            "scene-0000.exr", "scene-0000.png", "scene-0001.exr", "scene-0001.png",
            "scene-flipbook.exr", "scene-flipbook.png", "scene-report.json",
        ]  # fmt: skip
        files = {a["kind"]: a for a in artifacts if a["task"] is None}
        report = client.get(files["report"]["url"]).json()
        assert [p["overrides"][-1] for p in report["points"]] == [
            "volume.density=1.0", "volume.density=2.0"]  # fmt: skip
        layout = {k: v for k, v in report["flipbook"].items() if k != "cells"}
        assert layout == {"frames": 2, "columns": 2, "rows": 1, "frame_width": 32,
                          "frame_height": 32}  # fmt: skip
        assert report["flipbook"]["cells"][1]["uv"] == [0.5, 0.0, 1.0, 1.0]
        sheet = client.get(files["flipbook"]["url"])
        assert sheet.headers["etag"] == f'"{files["flipbook"]["file"].split(".")[0]}"'
        assert np.asarray(Image.open(io.BytesIO(sheet.content))).shape == (32, 64, 4)
        atlas = tmp_path / "flipbook.exr"
        atlas.write_bytes(client.get(files["flipbook_exr"]["url"]).content)
        flipbook = read_rgba(atlas)
        for point, left in ((0, 0), (1, 32)):  # each cell is its point's pixels, exactly
            exr = tmp_path / f"point{point}.exr"
            digest = done["tasks"][point]["result"]["images"][0]["exr"]
            exr.write_bytes(client.get(f"/v1/artifacts/{digest}.exr").content)
            assert np.array_equal(flipbook[:, left : left + 32], read_rgba(exr))
        assert client.get("/v1/openapi.json").json()["info"]["title"] == "vkvol render jobs"


def test_an_inline_scene_renders_with_its_own_glsl(service: Deployment, tmp_path: Path) -> None:
    """A user volume function sent with its scene; a compile error in it fails the job at once,
    naming the file and line."""
    user = (SCENES / "user-volume.toml").read_text().replace('"user/soft_sphere.glsl"',
                                                             '"soft_sphere.glsl"')  # fmt: skip
    glsl = (SCENES / "user" / "soft_sphere.glsl").read_text()
    small = ["image.width=32", "image.height=32"]
    with service.client() as client:
        good = client.post("/v1/jobs", json={"scene_toml": user, "name": "sphere", "set": small,
                                             "files": {"soft_sphere.glsl": glsl}})  # fmt: skip
        typo = {"soft_sphere.glsl": glsl + "\nbroken"}
        broken = client.post("/v1/jobs", json={"scene_toml": user, "set": small, "files": typo})
        assert good.status_code == 201 and broken.status_code == 201, (good.text, broken.text)
        done = wait_for(client, good.json()["id"])
        failed = wait_for(client, broken.json()["id"])
    assert done["state"] == "completed" and done["tasks"][0]["name"] == "sphere"
    # The same scene as JSON: the same pixels.
    with service.client() as client:
        as_json = client.post("/v1/jobs", json={"scene": tomllib.loads(user), "name": "sphere",
                                                "set": small,
                                                "files": {"soft_sphere.glsl": glsl}})  # fmt: skip
        assert as_json.status_code == 201, as_json.text
        same = wait_for(client, as_json.json()["id"])
        assert same["state"] == "completed"
        pixels = []
        for job in (done, same):
            digest = job["tasks"][0]["result"]["images"][0]["exr"]
            (tmp_path / f"{digest}.exr").write_bytes(
                client.get(f"/v1/artifacts/{digest}.exr").content
            )
            pixels.append(read_rgba(tmp_path / f"{digest}.exr"))
    assert np.array_equal(pixels[0], pixels[1])
    assert failed["state"] == "failed" and failed["tasks"][0]["attempt"] == 1
    assert "soft_sphere.glsl" in failed["error"], failed["error"]


def test_bad_input_is_a_4xx_naming_the_field_or_the_limit(service: Deployment) -> None:
    with service.client() as client:
        bad_key = client.post("/v1/jobs", json={"scene_file": str(SCENES / "fireball.toml"),
                                                "set": ["render.stepz=3"]})  # fmt: skip
        assert bad_key.status_code == 422
        detail = bad_key.json()["detail"]
        assert detail["field"] == "scene" and "render.stepz" in " ".join(detail["problems"])
        both = client.post("/v1/jobs", json={"scene_toml": "", "scene_file": "x.toml"})
        assert both.status_code == 422
        assert "exactly one of scene_toml, scene and scene_file" in both.text
        typed = client.post("/v1/jobs", json={"scene": {"camera": 3}})
        assert typed.status_code == 422 and "scene.toml: camera = 3: must be a table" in typed.text
        assert str(service.data) not in typed.text
        outside = client.post("/v1/jobs", json={"scene_file": "/etc/passwd"})
        assert outside.status_code == 403 and "not below a scene root" in outside.text
        huge = client.post("/v1/jobs", content=b"x" * (2 << 20),
                           headers={"Content-Type": "application/json"})  # fmt: skip
        assert huge.status_code == 413 and "MAX_REQUEST_BYTES" in huge.text
        chunked = client.post("/v1/jobs", content=iter([b"x" * (1 << 20)] * 3),
                              headers={"Content-Type": "application/json"})  # fmt: skip
        assert chunked.status_code == 413 and "MAX_REQUEST_BYTES" in chunked.text
        state = client.get("/v1/jobs", params={"state": "running"})
        assert state.status_code == 422 and "'running' is not one of" in state.text
        assert client.get("/v1/jobs/nope").status_code == 404
        assert client.get(f"/v1/artifacts/{'0' * 64}.exr").status_code == 404
        # Every limit names itself.
        box = {"scene_file": str(SCENES / "homogeneous-box.toml")}
        pixels = client.post("/v1/jobs", json={**box, "set": ["image.width=8192",
                                                              "image.height=8192"]})  # fmt: skip
        assert pixels.status_code == 422 and "VKVOL_SERVICE_MAX_PIXELS" in pixels.text
        assert "8192 x 8192 = 67108864 pixels" in pixels.text
        steps = client.post("/v1/jobs", json={**box, "set": ["render.steps=5000"]})
        assert steps.status_code == 422 and "render.steps = 5000" in steps.text
        assert "VKVOL_SERVICE_MAX_STEPS" in steps.text
        sweep = client.post("/v1/jobs", json={**box, "sweep": {"render.steps": "1:1001:1001"}})
        assert sweep.status_code == 422 and "1001 points" in sweep.text
        assert "VKVOL_SERVICE_MAX_TASKS" in sweep.text
        user = (SCENES / "user-volume.toml").read_text()
        glsl = (SCENES / "user" / "soft_sphere.glsl").read_text()
        source = client.post("/v1/jobs", json={"scene_toml": user, "files": {
            "soft_sphere.glsl": glsl + "//" + "x" * 70_000}})  # fmt: skip
        assert source.status_code == 422 and "VKVOL_SERVICE_MAX_SOURCE_BYTES" in source.text
        escape = client.post("/v1/jobs", json={"scene_toml": user,
                                               "files": {"../soft_sphere.glsl": glsl}})  # fmt: skip
        assert escape.status_code == 422 and "files" in escape.text
        # An inline scene reads only its own files: none elsewhere, not through an include.
        elsewhere = client.post("/v1/jobs", json={"scene_toml": user.replace(
            '"user/soft_sphere.glsl"', '"/etc/hostname"')})  # fmt: skip
        assert elsewhere.status_code == 403 and "/etc/hostname is outside" in elsewhere.text
        sneaky = client.post("/v1/jobs", json={"scene_toml": user, "files": {
            "user/soft_sphere.glsl": '#include "/etc/hostname"\n' + glsl}})  # fmt: skip
        assert sneaky.status_code == 403 and "/etc/hostname is outside" in sneaky.text
        for name in ("..%2F..%2Fservice.db", "%2E%2E", f"{'0' * 64}.exr%2F..%2F..%2Fx"):
            assert client.get(f"/v1/artifacts/{name}").status_code == 404
    with service.api.client(token=None) as anonymous:
        assert anonymous.get("/v1/jobs").status_code == 401
        assert anonymous.get("/v1/health").status_code == 200
    with service.api.client(token="wrong-token-wrong-token") as wrong:
        assert wrong.get("/v1/jobs").status_code == 401


def test_binding_beyond_loopback_needs_a_token(runner: Path, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "VKVOL_SERVICE_TOKEN"}
    done = run_cli("serve", "--host", "0.0.0.0", "--data", tmp_path, runner=runner, env=env)
    assert done.returncode == 2, done.describe()
    assert "--host 0.0.0.0: binding beyond loopback needs a bearer token" in done.stderr


def test_the_api_killed_mid_sweep_and_restarted_loses_nothing(deploy: Deploy, mode: str) -> None:
    """kill -9 of the API (in the embedded mode with its worker and its runner) while a sweep
    renders; restarted on the same data, it completes every point once, each EXR the same bytes
    as an undisturbed run's."""
    request = {"scene_file": str(SCENES / "fireball.toml"),
               "set": ["image.width=96", "image.height=96"],
               "sweep": {"render.steps": [24, 32, 40, 48, 56, 64]}}  # fmt: skip
    service = deploy(mode, lease_s=2.0)
    with service.client() as client:
        job = client.post("/v1/jobs", json=request).json()
        wait_until_some_completed_and_some_active(client, job["id"])
    service.kill_api()
    service.start_api()
    with service.client() as client:
        done = wait_for(client, job["id"], seconds=120)
    assert done["state"] == "completed", done
    assert [t["state"] for t in done["tasks"]] == ["completed"] * 6
    if mode == "embedded":
        # The task cut short ran again (attempt 2), unless it finished in the instant before
        # the kill; in the redis mode the workers went on undisturbed.
        assert sorted(t["attempt"] for t in done["tasks"])[:-1] == [1] * 5
    assert max(t["attempt"] for t in done["tasks"]) <= 2
    assert_same_images(done, undisturbed_run(deploy, mode, request), service.data)


def test_a_worker_killed_mid_task_loses_nothing(deploy: Deploy) -> None:
    """kill -9 of a `vkvol worker` (and its runner) in the middle of a task: the task's lease
    expires, another worker renders it again as attempt 2, it completes once, and its EXR is
    the same bytes as an undisturbed run's."""
    request = {"scene_file": str(SCENES / "fireball.toml"),
               "set": ["image.width=96", "image.height=96"],
               "sweep": {"render.steps": [24, 32, 40, 48]}}  # fmt: skip
    service = deploy("redis", lease_s=2.0, workers=1)
    with service.client() as client:
        job = client.post("/v1/jobs", json=request).json()
        wait_until_some_completed_and_some_active(client, job["id"])
        service.kill_worker(service.workers[0])
        cut = [t["index"] for t in client.get(f"/v1/jobs/{job['id']}").json()["tasks"]
               if t["state"] == "active"]  # fmt: skip
        service.start_worker()
        done = wait_for(client, job["id"], seconds=120)
    assert done["state"] == "completed", done
    assert len(cut) == 1
    attempts = {t["index"]: t["attempt"] for t in done["tasks"]}
    assert attempts == {i: 2 if i in cut else 1 for i in range(4)}
    assert_same_images(done, undisturbed_run(deploy, "redis", request), service.data)


def wait_until_some_completed_and_some_active(client: object, job_id: str) -> None:
    deadline = time.monotonic() + 60
    while True:
        tasks = client.get(f"/v1/jobs/{job_id}").json()["tasks"]  # type: ignore[attr-defined]
        states = [t["state"] for t in tasks]
        if "completed" in states and "active" in states:
            return
        assert time.monotonic() < deadline, states
        time.sleep(0.05)


def undisturbed_run(deploy: Deploy, mode: str, request: dict) -> dict:
    """The same job, in a deployment of its own."""
    calm = deploy(mode)
    with calm.client() as client:
        return wait_for(client, client.post("/v1/jobs", json=request).json()["id"], seconds=120)


def assert_same_images(done: dict, undisturbed: dict, data: Path) -> None:
    for cut, clean in zip(done["tasks"], undisturbed["tasks"], strict=True):
        (first,), (second,) = cut["result"]["images"], clean["result"]["images"]
        assert first["exr"] == second["exr"]  # the same digest: the same bytes
        digest = first["exr"]
        stored = data / "artifacts" / digest[:2] / f"{digest}.exr"
        assert hashlib.sha256(stored.read_bytes()).hexdigest() == digest


def test_a_job_canceled_while_rendering_stays_canceled(service: Deployment) -> None:
    """Cancel while a task renders: its runner is killed, the job ends canceled, no artifact of
    the canceled tasks appears, and it stays canceled."""
    request = {"scene_file": str(SCENES / "fireball.toml"),
               "set": ["image.width=256", "image.height=256", "render.steps=400"],
               "sweep": {"volume.density": [1.0, 1.5, 2.0]}}  # fmt: skip
    with service.client() as client:
        job = client.post("/v1/jobs", json=request).json()
        deadline = time.monotonic() + 60
        while client.get(f"/v1/jobs/{job['id']}").json()["state"] != "active":
            assert time.monotonic() < deadline
            time.sleep(0.05)
        asked = client.post(f"/v1/jobs/{job['id']}/cancel")
        assert asked.status_code == 200
        assert asked.json()["state"] in ("cancel-requested", "canceled")
        done = wait_for(client, job["id"], seconds=60)
        assert done["state"] == "canceled"
        time.sleep(3)  # what a late writer would need to write
        after = client.get(f"/v1/jobs/{job['id']}").json()
    assert after["state"] == "canceled"
    assert all(t["state"] == "canceled" and t["result"] is None for t in after["tasks"])
    stored = list((service.data / "artifacts").rglob("*.exr"))
    assert stored == []


def test_200_concurrent_submissions_are_all_kept(deploy: Deploy, mode: str) -> None:
    """200 submissions at once, from 50 threads, to an API whose workers are stopped: every one
    is accepted with its own job, and every job is listed with its task queued (in the redis
    mode, with its message in Redis)."""
    from concurrent.futures import ThreadPoolExecutor

    service = deploy(mode, workers=0)  # worker processes: the redis mode's only
    if mode == "embedded":  # an API without a worker
        service.kill_api(signal.SIGTERM)
        service.start_api("--workers", "0")
    scene = (SCENES / "homogeneous-box.toml").read_text()

    def submit(i: int) -> tuple[int, str]:
        with service.client() as client:
            made = client.post("/v1/jobs", json={"scene_toml": scene, "set": [
                "image.width=8", "image.height=8", f"volume.density={1 + i / 100}"]})  # fmt: skip
            return made.status_code, made.json().get("id", made.text)

    with ThreadPoolExecutor(50) as pool:
        answers = list(pool.map(submit, range(200)))
    assert [code for code, _ in answers] == [201] * 200, answers
    ids = {job_id for _, job_id in answers}
    assert len(ids) == 200
    with service.client() as client:
        listed = client.get("/v1/jobs", params={"state": "queued", "limit": 500}).json()
    assert {job["id"] for job in listed} == ids
    assert all([t["state"] for t in job["tasks"]] == ["queued"] for job in listed)
    if mode == "redis":
        import redis

        messages = redis.Redis.from_url(service.broker).hlen("dramatiq:vkvol.msgs")
        assert messages == 200


def test_the_client_is_one_line_of_a_build_step(
    service: Deployment, runner: Path, tmp_path: Path
) -> None:
    common = ["--server", service.api.url, "--token-file", service.folder / "token"]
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
        "homogeneous-box-flipbook.exr", "homogeneous-box-flipbook.png",
        "homogeneous-box-report.json",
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
    # A scene sent by path is checked by the service; one sent as text is read here first.
    refused = run_cli("submit", SCENES / "fireball.toml", "--by-path", *common, "--set",
                      "render.stepz=3", runner=runner)  # fmt: skip
    assert refused.returncode == 2, refused.describe()
    assert "the service refused the job (422): scene: " in refused.stderr
    assert "render.stepz" in refused.stderr
    local = run_cli("submit", SCENES / "fireball.toml", *common, "--set", "render.stepz=3",
                    runner=runner)  # fmt: skip
    assert local.returncode == 2 and "render.stepz: unknown key" in local.stderr
    missing = run_cli("cancel", "no-such-job", *common, runner=runner)
    assert missing.returncode == 2 and "404: no job no-such-job" in missing.stderr


def test_retention_removes_finished_jobs_and_their_files(deploy: Deploy) -> None:
    """With a retention age, a finished job goes with the files only it named, while a queued
    one stays (the API's retention pass, configured by the environment)."""
    service = deploy("embedded", env={"VKVOL_SERVICE_RETENTION_DAYS": str(2 / 86400),
                                      # A grace over a task's store-then-record gap.
                                      "VKVOL_SERVICE_RETENTION_GRACE_S": "1",
                                      "VKVOL_SERVICE_RETENTION_EVERY_S": "0.5"})  # fmt: skip
    with service.client() as client:
        small = {"scene_file": str(SCENES / "homogeneous-box.toml"),
                 "set": ["image.width=16", "image.height=16"]}  # fmt: skip
        job = client.post("/v1/jobs", json=small)
        done = wait_for(client, job.json()["id"])
        assert done["state"] == "completed"
        png = f"/v1/artifacts/{done['tasks'][0]['result']['images'][0]['png']}.png"
        assert client.get(png).status_code == 200
        # A pass deletes the job's rows first and its files after (never a job that names a
        # missing file), so the job can be gone a moment before its files are.
        deadline = time.monotonic() + 30
        for url, what in ((f"/v1/jobs/{done['id']}", "the job"), (png, "its PNG")):
            while (status := client.get(url).status_code) != 404:
                assert status == 200, (
                    f"GET {url}: {status}; the service's log:\n"
                    + service.log.read_text(errors="replace")[-4000:]
                )
                assert time.monotonic() < deadline, f"retention did not remove {what}"
                time.sleep(0.25)
        assert list((service.data / "artifacts").rglob("*.png")) == []


def test_priorities_order_the_work_in_both_modes(deploy: Deploy, mode: str) -> None:
    """A low-priority job submitted first and an urgent one after, while no worker runs: the
    one worker that then starts renders the urgent one first (in the redis mode although its
    message was sent second)."""
    box = {"scene_file": str(SCENES / "homogeneous-box.toml"),
           "set": ["image.width=16", "image.height=16"]}  # fmt: skip
    service = deploy(mode, workers=0)  # worker processes: the redis mode's only
    if mode == "embedded":
        service.kill_api(signal.SIGTERM)
        service.start_api("--workers", "0")
    with service.client() as client:
        low = client.post("/v1/jobs", json={**box, "priority": -5}).json()
        denser = [*box["set"], "volume.density=2.0"]
        urgent = client.post("/v1/jobs", json={**box, "priority": 50, "set": denser})
        assert urgent.status_code == 201, urgent.text
    if mode == "embedded":
        service.kill_api(signal.SIGTERM)
        service.start_api("--workers", "1")
    else:
        service.start_worker()
    with service.client() as client:
        first = wait_for(client, urgent.json()["id"])
        second = wait_for(client, low["id"])
    assert first["state"] == second["state"] == "completed"
    assert first["updated_at"] < second["updated_at"]
