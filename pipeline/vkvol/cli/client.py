"""The service's client for build scripts: `vkvol submit SCENE.toml --server URL [--param ...]
[--set ...] [--wait] [--download DIR]`, `vkvol jobs --server URL [--state S]` and `vkvol cancel
JOB --server URL`. A build step is one line: `submit --wait` exits 0 when the job completed, 1
when it failed or was canceled (with its error), 2 for a bad command line or a refused job."""

from __future__ import annotations

import argparse
import os
import sys
import time
import uuid
from pathlib import Path
from typing import Any

from vkvol_service.outputs import OUTPUTS

from .common import add_overrides, error

EXIT_FAILED = 1
EXIT_USAGE = 2
FINAL = ("completed", "failed", "canceled")


def _add_server(command: argparse.ArgumentParser) -> None:
    command.add_argument("--server", required=True, metavar="URL",
                         help="the service, e.g. http://127.0.0.1:8000")  # fmt: skip
    command.add_argument("--token-file", type=Path, metavar="FILE",
                         help="the bearer token (else $VKVOL_SERVICE_TOKEN)")  # fmt: skip


def add_parser(commands: Any) -> None:
    submit = commands.add_parser("submit", help="queue a render job on a vkvol service",
                                 description=__doc__)  # fmt: skip
    submit.add_argument("scene", type=Path, metavar="SCENE.toml")
    _add_server(submit)
    add_overrides(submit)
    submit.add_argument("--param", action="append", default=[], metavar="KEY=V1,V2|START:STOP:N",
                        help="a swept scene key, as vkvol sweep takes it (repeatable)")  # fmt: skip
    submit.add_argument("--priority", type=int, default=0, help="-100 to 100 (default 0)")
    submit.add_argument("--by-path", action="store_true",
                        help="name the scene file for the server to read (below its "
                        "--scene-root) instead of sending its text")  # fmt: skip
    submit.add_argument("--idempotency-key", metavar="KEY",
                        help="a retried submission with the same key is the same job "
                        "(default: a new key)")  # fmt: skip
    submit.add_argument("--wait", action="store_true", help="wait for the job to end")
    submit.add_argument("--download", type=Path, metavar="DIR",
                        help="with --wait: write the job's artifacts into DIR (each image's "
                        "EXR and PNG, the job's report and flipbook, as --output "
                        "asks)")  # fmt: skip
    submit.add_argument("--output", action="append", choices=OUTPUTS, metavar="KIND",
                        help=f"what the job keeps for download, repeatable: {', '.join(OUTPUTS)} "
                        "(default all)")  # fmt: skip
    submit.set_defaults(run=run_submit)
    jobs = commands.add_parser("jobs", help="list the jobs of a vkvol service")
    _add_server(jobs)
    jobs.add_argument("--state", help="only jobs in this state")
    jobs.set_defaults(run=run_jobs)
    cancel = commands.add_parser("cancel", help="cancel a job on a vkvol service")
    cancel.add_argument("job", metavar="JOB")
    _add_server(cancel)
    cancel.set_defaults(run=run_cancel)


def _client(args: argparse.Namespace) -> Any:
    import httpx

    token = os.environ.get("VKVOL_SERVICE_TOKEN")
    if args.token_file is not None:
        token = args.token_file.read_text(encoding="utf-8").strip()
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    return httpx.Client(base_url=args.server.rstrip("/"), headers=headers, timeout=30)


def _detail(response: Any) -> str:
    try:
        detail = response.json().get("detail")
    except ValueError:
        detail = response.text
    if isinstance(detail, dict) and "problems" in detail:
        return f"{detail.get('field', '')}: " + "; ".join(detail["problems"])
    return str(detail)


def _sweep(params: list[str]) -> dict[str, Any] | None:
    from ..sweep.params import ValueRange, parse_param

    sweep: dict[str, Any] = {}
    for text in params:
        param = parse_param(text)
        spec = text.partition("=")[2].strip()
        sweep[param.key] = spec if isinstance(param.values, ValueRange) else list(param.values)
    return sweep or None


def run_submit(args: argparse.Namespace) -> int:
    import httpx

    from ..job.stage import StageError
    from ..scene import SceneError

    if args.download is not None and not args.wait:
        error("--download needs --wait")
        return EXIT_USAGE
    try:
        sweep = _sweep(args.param)
        body: dict[str, Any] = {"set": args.overrides, "sweep": sweep, "priority": args.priority}
        if args.output:
            body["outputs"] = sorted(set(args.output))
        if args.by_path:
            body["scene_file"] = str(args.scene.absolute())
        else:
            body["scene_toml"] = args.scene.read_text(encoding="utf-8")
            body["name"] = args.scene.stem
            body["files"] = _files(args.scene, args.overrides)
    except SceneError as problem:
        error("; ".join(problem.problems))
        return EXIT_USAGE
    except OSError as problem:
        error(f"{args.scene}: cannot read: {problem.strerror or problem}")
        return EXIT_USAGE
    except StageError as problem:
        error(str(problem))
        return EXIT_USAGE
    key = args.idempotency_key or uuid.uuid4().hex
    try:
        with _client(args) as client:
            # Retried on a dropped connection with the same key: never two jobs.
            for attempt in range(3):
                try:
                    response = client.post("/v1/jobs", json=body,
                                           headers={"Idempotency-Key": key})  # fmt: skip
                    break
                except httpx.TransportError:
                    if attempt == 2:
                        raise
                    time.sleep(1 + attempt)
            if response.status_code not in (200, 201):
                error(f"the service refused the job ({response.status_code}): "
                      f"{_detail(response)}")  # fmt: skip
                return EXIT_USAGE if response.status_code < 500 else EXIT_FAILED
            job = response.json()
            print(f"vkvol: job {job['id']} ({len(job['tasks'])} task(s)) {job['state']}")
            if not args.wait:
                return 0
            job = _wait(client, job)
            if job["state"] != "completed":
                error(f"job {job['id']} {job['state']}: {job['error'] or 'no error given'}")
                return EXIT_FAILED
            if args.download is not None:
                _download(client, job, args.download)
            return 0
    except httpx.HTTPError as problem:
        error(f"cannot reach {args.server}: {problem}")
        return EXIT_FAILED


def _wait(client: Any, job: dict[str, Any]) -> dict[str, Any]:
    seen = None
    while job["state"] not in FINAL:
        time.sleep(0.5)
        job = client.get(f"/v1/jobs/{job['id']}").json()
        done = sum(t["state"] == "completed" for t in job["tasks"])
        now = (job["state"], done)
        if now != seen:
            print(f"vkvol: job {job['id']} {job['state']}: {done}/{len(job['tasks'])} done",
                  file=sys.stderr)  # fmt: skip
            seen = now
    print(f"vkvol: job {job['id']} {job['state']}")
    return job


def _files(scene_path: Path, overrides: list[str]) -> dict[str, str]:
    """The files an inline scene names below its folder (a user volume's GLSL and the files of
    the user's that it includes), by relative path."""
    from ..job.stage import include_closure
    from ..scene import load_scene

    source = getattr(load_scene(scene_path, overrides).volume, "source", None)
    if source is None:
        return {}
    folder = scene_path.absolute().parent
    files = {}
    for path in include_closure(Path(source)):
        try:
            relative = path.absolute().relative_to(folder)
        except ValueError:
            raise OSError(f"{path} is not below the scene's folder: send it with --by-path, "
                          "to a server whose scene roots hold it") from None  # fmt: skip
        files[relative.as_posix()] = path.read_text(encoding="utf-8")
    return files


def _download(client: Any, job: dict[str, Any], folder: Path) -> None:
    from ..files import write_bytes

    listed = client.get(f"/v1/jobs/{job['id']}/artifacts")
    listed.raise_for_status()
    for artifact in listed.json():
        response = client.get(artifact["url"])
        response.raise_for_status()
        path = write_bytes(folder / Path(artifact["name"]).name, response.content)
        print(f"  {path}")


def run_jobs(args: argparse.Namespace) -> int:
    import httpx

    try:
        with _client(args) as client:
            params = {"state": args.state} if args.state else {}
            response = client.get("/v1/jobs", params=params)
            if response.status_code != 200:
                error(f"{response.status_code}: {_detail(response)}")
                return EXIT_USAGE
            for job in response.json():
                done = sum(t["state"] == "completed" for t in job["tasks"])
                print(f"{job['id']}  {job['state']:<16} {done}/{len(job['tasks'])} done")
            return 0
    except httpx.HTTPError as problem:
        error(f"cannot reach {args.server}: {problem}")
        return EXIT_FAILED


def run_cancel(args: argparse.Namespace) -> int:
    import httpx

    try:
        with _client(args) as client:
            response = client.post(f"/v1/jobs/{args.job}/cancel")
            if response.status_code != 200:
                error(f"{response.status_code}: {_detail(response)}")
                return EXIT_USAGE
            print(f"vkvol: job {args.job} {response.json()['state']}")
            return 0
    except httpx.HTTPError as problem:
        error(f"cannot reach {args.server}: {problem}")
        return EXIT_FAILED
