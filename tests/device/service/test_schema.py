"""Schemathesis against the API's own OpenAPI document, on a real `vkvol serve` (its workers
off, so that the requests it makes are answered and nothing renders): every operation, with
inputs generated from the schema and past it, never answers 5xx and answers what the document
says it may (status codes, content types, bodies that match their schemas)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from support.service import TOKEN

from .conftest import Deploy

ST = Path(sys.executable).with_name("st")


def test_no_request_the_schema_allows_makes_a_5xx(deploy: Deploy, tmp_path: Path) -> None:
    service = deploy("embedded")
    service.kill_api()
    service.start_api("--workers", "0")
    done = subprocess.run(
        [str(ST), "run", f"{service.api.url}/v1/openapi.json",
         "--checks", "not_a_server_error,status_code_conformance,content_type_conformance,"
         "response_schema_conformance",
         "--header", f"Authorization: Bearer {TOKEN}",
         "--max-examples", "10", "--seed", "20261215", "--workers", "2",
         "--request-timeout", "20", "--generation-database", "none",
         "--report", "junit", "--report-dir", str(tmp_path)],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-6000:] + done.stderr[-2000:]
