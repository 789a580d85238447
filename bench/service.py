"""The render-job service's benchmarks, real processes side by side in one run, in both modes
(embedded: `vkvol serve` with SQLite and its worker threads; redis: `vkvol serve` and
`vkvol worker` processes over PostgreSQL and Redis, started here as the tests start them):

1. submit latency, p50 and p99, with 50 concurrent clients (an API whose workers are off, so
   that only the API is measured): 50 threads, each with its own connection, submit 10 jobs;
   with the submissions per second they make, and the p50 of one client alone (with 50
   clients on 2 cores the latency is mostly the queue: about 50 times one submission's time);
2. per-task overhead: a job of 8 small renders through the service, from submission until it
   completed, against the same 8 renders as 8 `vkvol-runner render` processes run directly one
   after another (what a task costs beyond its runner process); three rounds, the two side by
   side in each (a new step count each round, so that nothing is a cache hit), the medians;
3. a cache hit: the same job submitted again (a new Idempotency-Key): from submission until it
   completed, no render being run;
4. throughput with one worker against two (threads in the embedded mode, processes in the
   redis mode): 16 renders.

    .venv/bin/python bench/service.py [--out bench/out/service]

Writes DIR/service.md. Not a test: on a shared 2-core machine only the ratios of one run mean
much, and lavapipe spreads one render over both cores, so two workers on 2 cores are not
expected to double the throughput.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pipeline"))
sys.path.insert(0, str(ROOT / "service"))
sys.path.insert(0, str(ROOT / "tests"))

from support.service import Deployment, Postgres, Redis, wait_for  # noqa: E402
from vkvol.job.build import build_job, write_job  # noqa: E402
from vkvol.job.stage import Stager  # noqa: E402
from vkvol.runner import find_runner  # noqa: E402
from vkvol.scene import load_scene  # noqa: E402

SCENE = ROOT / "scenes" / "homogeneous-box.toml"
SMALL = ["image.width=64", "image.height=64"]
CLIENTS, PER_CLIENT = 50, 10
TASKS = 8
ROUNDS = 3
THROUGHPUT_TASKS = 16


def _request(values: list[float], extra: list[str] | None = None) -> dict[str, Any]:
    return {"scene_file": str(SCENE), "set": SMALL + (extra or []),
            "sweep": {"volume.density": values}}  # fmt: skip


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def submit_latency(service: Deployment) -> dict[str, float]:
    scene = SCENE.read_text()

    def client(n: int) -> list[float]:
        times = []
        with service.client() as session:
            for i in range(PER_CLIENT):
                body = {"scene_toml": scene, "set": [*SMALL, f"volume.density={1 + n + i / 100}"]}
                start = time.perf_counter()
                made = session.post("/v1/jobs", json=body)
                times.append(time.perf_counter() - start)
                assert made.status_code == 201, made.text
        return times

    alone = client(CLIENTS) + client(CLIENTS + 1)
    start = time.perf_counter()
    with ThreadPoolExecutor(CLIENTS) as pool:
        latencies = [t for times in pool.map(client, range(CLIENTS)) for t in times]
    rate = len(latencies) / (time.perf_counter() - start)
    return {"p50_ms": 1000 * _percentile(latencies, 0.5),
            "p99_ms": 1000 * _percentile(latencies, 0.99), "count": len(latencies),
            "per_s": rate, "alone_p50_ms": 1000 * _percentile(alone, 0.5)}  # fmt: skip


def _job_seconds(service: Deployment, request: dict[str, Any]) -> tuple[float, dict]:
    with service.client() as client:
        start = time.perf_counter()
        made = client.post("/v1/jobs", json=request)
        assert made.status_code == 201, made.text
        done = wait_for(client, made.json()["id"], seconds=600)
        elapsed = time.perf_counter() - start
    assert done["state"] == "completed", done
    return elapsed, done


def direct_runs(work: Path, values: list[float], extra: list[str]) -> float:
    """The same renders as one runner process each, one after another."""
    runner = find_runner()
    total = 0.0
    for n, value in enumerate(values):
        folder = work / f"direct{n}"
        stager = Stager(folder)
        scene = load_scene(SCENE, [*SMALL, *extra, f"volume.density={value}"])
        job = write_job(build_job(scene, f"p{n}", stager, origin=str(SCENE)), folder)
        start = time.perf_counter()
        subprocess.run([str(runner), "render", str(job), "--out", str(folder / "out")],
                       check=True, capture_output=True)  # fmt: skip
        total += time.perf_counter() - start
    return total


def measure(mode: str, work: Path, postgres: Postgres | None) -> dict[str, Any]:
    runner = find_runner()
    results: dict[str, Any] = {}

    def deploy(name: str, **options: Any) -> tuple[Deployment, Redis | None]:
        folder = work / f"{mode}-{name}"
        folder.mkdir(parents=True)
        redis = None
        if mode == "redis":
            assert postgres is not None
            redis = Redis(folder)
            options = {"database": postgres.database(), "broker": redis.url, **options}
        return Deployment(mode, folder, runner, **options), redis

    def close(service: Deployment, redis: Redis | None) -> None:
        service.stop()
        if redis is not None:
            redis.stop()

    # 1. Submit latency, the workers off.
    service, redis = deploy("latency", workers=0)
    if mode == "embedded":
        service.kill_api()
        service.start_api("--workers", "0")
    results["submit"] = submit_latency(service)
    close(service, redis)

    # 2 and 3. Per-task overhead and the cache hit, one worker.
    values = [1.0 + i / 4 for i in range(TASKS)]
    service, redis = deploy("overhead", workers=1)
    rounds = []
    for n in range(ROUNDS):
        steps = [f"render.steps={64 + n}"]
        seconds, _ = _job_seconds(service, _request(values, steps))
        direct = direct_runs(work / f"{mode}-direct{n}", values, steps)
        rounds.append((seconds, direct))
    seconds = statistics.median(s for s, _ in rounds)
    direct = statistics.median(d for _, d in rounds)
    per_task = statistics.median(1000 * (s - d) / TASKS for s, d in rounds)
    results["overhead"] = {"service_s": seconds, "direct_s": direct, "per_task_ms": per_task}
    hit, done = _job_seconds(service, _request(values, ["render.steps=64"]))
    assert all(t["result"]["cached"] for t in done["tasks"])
    results["cache_hit_ms"] = 1000 * hit
    close(service, redis)

    # 4. Throughput, one worker against two.
    for workers in (1, 2):
        many = [1.0 + i / 8 for i in range(THROUGHPUT_TASKS)]
        extra = ["image.width=128", "image.height=128", f"render.steps={100 + workers}"]
        if mode == "embedded":
            service, redis = deploy(f"throughput{workers}")
            service.kill_api()
            service.start_api("--workers", str(workers))
        else:
            service, redis = deploy(f"throughput{workers}", workers=workers)
        seconds, _ = _job_seconds(service, _request(many, extra))
        results[f"throughput_{workers}"] = THROUGHPUT_TASKS / seconds
        close(service, redis)
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "service")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="vkvol-bench-service-"))
    postgres = Postgres()
    try:
        found = {mode: measure(mode, work, postgres) for mode in ("embedded", "redis")}
    finally:
        postgres.stop()
        shutil.rmtree(work, ignore_errors=True)
    lines = [
        "| mode | submit p50 ms, 1 client | submit p50 ms, 50 clients | p99 ms | submits/s | "
        "per-task overhead ms | cache hit ms | tasks/s, 1 worker | tasks/s, 2 workers | 2 / 1 |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for mode, r in found.items():
        lines.append(
            f"| {mode} | {r['submit']['alone_p50_ms']:.1f} | {r['submit']['p50_ms']:.1f} | "
            f"{r['submit']['p99_ms']:.1f} | {r['submit']['per_s']:.0f} | "
            f"{r['overhead']['per_task_ms']:.0f} | {r['cache_hit_ms']:.0f} | "
            f"{r['throughput_1']:.2f} | {r['throughput_2']:.2f} | "
            f"{r['throughput_2'] / r['throughput_1']:.2f} |"
        )
    detail = [f"- {mode}: {TASKS} renders {r['overhead']['service_s']:.2f} s through the "
              f"service, {r['overhead']['direct_s']:.2f} s as runner processes"
              for mode, r in found.items()]  # fmt: skip
    text = "\n".join([*lines, "", *detail]) + "\n"
    (args.out / "service.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
