"""The service's live views in both modes (real `vkvol serve` and `vkvol worker` processes on
lavapipe): a job's event stream follows a sweep from queued to completed, its progress never
going back, and ends; the jobs stream lists a job as it is submitted and as it completes, with
its thumbnail; /metrics, computed from the database, counts the completed tasks' durations, the
tasks by state and the fault of a job whose shader fails; none of them answers without the
token."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
from prometheus_client.parser import text_string_to_metric_families
from support.paths import DATA, SCENES
from support.service import Deployment, wait_for

SMALL = ["image.width=32", "image.height=32"]
SWEEP = {"scene_file": str(SCENES / "homogeneous-box.toml"), "set": SMALL,
         "sweep": {"volume.density": [1.0, 2.0]}}  # fmt: skip


def events(stream: httpx.Response) -> Iterator[tuple[str, Any]]:
    """The server-sent events of a response as (event name, JSON data), until it ends."""
    name, data = "message", []
    for line in stream.iter_lines():
        if line == "":
            if data:
                yield name, json.loads("\n".join(data))
            name, data = "message", []
        elif line.startswith(":"):
            continue  # a comment: the keep-alive
        else:
            field, _, value = line.partition(":")
            value = value.removeprefix(" ")
            if field == "event":
                name = value
            elif field == "data":
                data.append(value)


def test_a_jobs_event_stream_follows_it_to_its_end(service: Deployment) -> None:
    with service.client() as client:
        job = client.post("/v1/jobs", json=SWEEP).json()
        with client.stream("GET", f"/v1/jobs/{job['id']}/events") as stream:
            assert stream.status_code == 200
            assert stream.headers["content-type"].startswith("text/event-stream")
            # The loop ends because the server ends the stream (a hung one is a read timeout).
            seen = list(events(stream))
        final = client.get(f"/v1/jobs/{job['id']}").json()
        with client.stream("GET", f"/v1/jobs/{job['id']}/events") as stream:
            after = list(events(stream))
        assert client.get("/v1/jobs/no-such-job/events").status_code == 404
    assert {name for name, _ in seen} == {"job"}
    states = [data["state"] for _, data in seen]
    assert states[0] in ("queued", "active") and states[-1] == "completed", states
    assert states.count("completed") == 1
    progress = [data["progress"] for _, data in seen]
    assert progress == sorted(progress) and progress[0] < 1.0 and progress[-1] == 1.0, progress
    assert seen[-1][1] == final  # the same job as GET /v1/jobs/{id} gives
    # Nothing is sent twice: each event shows a change.
    assert all(a != b for (_, a), (_, b) in zip(seen, seen[1:], strict=False))
    # Opened on a job that ended: that job, at once, and the end.
    assert after == [("job", final)]


def test_the_jobs_stream_lists_a_job_as_it_comes_and_completes(service: Deployment) -> None:
    with service.client() as client:
        with client.stream("GET", "/v1/events") as stream:
            listed = events(stream)
            assert next(listed) == ("jobs", [])  # a fresh deployment
            job = client.post("/v1/jobs", json={**SWEEP, "sweep": None}).json()
            briefs = []
            deadline = time.monotonic() + 60
            for name, jobs in listed:
                assert name == "jobs" and time.monotonic() < deadline
                briefs.append(jobs[0])
                if jobs[0]["state"] == "completed":
                    break
        (image,) = client.get(f"/v1/jobs/{job['id']}").json()["tasks"][0]["result"]["images"]
        thumbnail = briefs[-1]["thumbnail"]
        png = client.get(f"/v1/artifacts/{thumbnail}")
    # The stream shows each change it sees, in order; a 32x32 box can be done within one of its
    # polls (POLL_S), so the job may first be seen completed.
    order = ["queued", "active", "completed"]
    states = [order.index(brief["state"]) for brief in briefs]
    assert states == sorted(states), briefs
    assert all(b["thumbnail"] is None for b in briefs if b["state"] != "completed"), briefs
    assert briefs[-1] == {
        "id": job["id"], "state": "completed", "progress": 1.0, "tasks": 1,
        "name": "homogeneous-box", "thumbnail": f"{image['png']}.png",
        "created_at": job["created_at"],
    }  # fmt: skip
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"


def broken_scene() -> dict[str, Any]:
    """An inline scene sent with its user GLSL, which does not compile (a misspelt `max`)."""
    case = DATA / "validate" / "cases" / "user-sphere"
    source = (case / "soft_sphere.glsl").read_text().replace("float s = max(", "float s = maxx(")
    return {"scene_toml": (case / "scene.toml").read_text(),
            "files": {"soft_sphere.glsl": source}}  # fmt: skip


def samples(text: str) -> dict[tuple[str, frozenset[tuple[str, str]]], float]:
    return {
        (sample.name, frozenset(sample.labels.items())): sample.value
        for family in text_string_to_metric_families(text)
        for sample in family.samples
    }


def test_metrics_count_tasks_durations_and_faults(service: Deployment, tmp_path: Path) -> None:
    def value(name: str, **labels: str) -> float:
        return metrics[(name, frozenset(labels.items()))]

    with service.client() as client:
        empty = client.get("/metrics")
        assert empty.status_code == 200 and empty.headers["content-type"].startswith("text/plain")
        metrics = samples(empty.text)
        assert value("vkvol_tasks", state="queued") == 0
        assert value("vkvol_task_duration_seconds_count") == 0
        good = client.post("/v1/jobs", json=SWEEP).json()
        bad = client.post("/v1/jobs", json={**broken_scene(), "name": "broken",
                                            "set": SMALL}).json()  # fmt: skip
        assert wait_for(client, good["id"])["state"] == "completed"
        failed = wait_for(client, bad["id"])
        assert failed["state"] == "failed" and "'maxx'" in failed["error"], failed
        text = client.get("/metrics").text
    metrics = samples(text)
    assert value("vkvol_jobs", state="completed") == 1 and value("vkvol_jobs", state="failed") == 1
    assert value("vkvol_tasks", state="completed") == 2
    assert value("vkvol_tasks", state="failed") == 1
    assert value("vkvol_tasks", state="queued") == 0 and value("vkvol_tasks", state="active") == 0
    assert value("vkvol_task_duration_seconds_count") == 2  # the completed tasks only
    assert value("vkvol_task_duration_seconds_bucket", le="+Inf") == 2
    # A render, not a no-op: a runner process makes its Vulkan device (about 40 ms here) first.
    assert value("vkvol_task_duration_seconds_bucket", le="0.025") == 0
    assert 0.05 < value("vkvol_task_duration_seconds_sum") < 120
    buckets = [v for (name, _), v in metrics.items() if name.endswith("_bucket")]
    assert buckets == sorted(buckets)  # cumulative
    # The shader error is the runner's refusal, at the first attempt, not retried.
    faults = {dict(labels)["kind"]: v for (name, labels), v in metrics.items()
              if name == "vkvol_task_faults_total"}  # fmt: skip
    assert faults == {"runner": 1}, faults
    assert value("vkvol_task_attempts_total") == 3


def test_the_live_views_need_the_token(service: Deployment) -> None:
    with service.client() as client:
        job = client.post("/v1/jobs", json={**SWEEP, "sweep": None}).json()
    with service.api.client(token=None) as anonymous:
        for path in ("/metrics", "/v1/events", f"/v1/jobs/{job['id']}/events",
                     "/v1/jobs/no-such-job/events"):  # fmt: skip
            answer = anonymous.get(path)
            assert answer.status_code == 401, (path, answer.text)
            assert answer.headers["www-authenticate"] == "Bearer"
        # The page holds no data of its own: it asks for the token when the API answers 401.
        page = anonymous.get("/")
        assert page.status_code == 200 and "<title>vkvol render jobs</title>" in page.text
        assert anonymous.get(f"/jobs/{job['id']}").text == page.text
        assert anonymous.get("/web/app.js").status_code == 200
    with service.api.client(token="wrong-token-wrong-token") as wrong:
        assert wrong.get("/metrics").status_code == 401
