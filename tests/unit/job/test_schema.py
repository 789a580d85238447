"""The generated contract files and the runner-output models: docs/schema/*.schema.json and the
key tables of docs/job-format.md are what the models generate (stale copies are found, and
rewritten), and the manifest and event models refuse unknown keys and have no defaults."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import pytest
from pydantic import BaseModel, ValidationError
from support.paths import REPO_ROOT
from vkvol.job import manifest as contract
from vkvol.job.manifest import Manifest, parse_event
from vkvol.job.schema import JOB_FORMAT, SCHEMA_DIR, schemas, write_docs


def test_the_committed_schemas_and_key_tables_are_current() -> None:
    stale = write_docs(REPO_ROOT, check=True)
    assert stale == [], (
        f"stale generated files {stale}: run `.venv/bin/python -m vkvol.job.schema --write`"
    )


def copy_docs(tmp_path: Path) -> Path:
    root = tmp_path / "checkout"
    shutil.copytree(REPO_ROOT / SCHEMA_DIR, root / SCHEMA_DIR)
    shutil.copyfile(REPO_ROOT / JOB_FORMAT, root / JOB_FORMAT)
    return root


def test_a_stale_copy_is_found_and_rewritten(tmp_path: Path) -> None:
    root = copy_docs(tmp_path)
    schema = root / SCHEMA_DIR / "manifest.schema.json"
    schema.write_text(schema.read_text().replace('"wall_ms"', '"wall_seconds"'))
    doc = root / JOB_FORMAT
    doc.write_text(doc.read_text().replace("`images[].volume.density`", "`images[].density`"))
    assert sorted(write_docs(root, check=True)) == sorted([schema, doc])
    assert "wall_seconds" in schema.read_text(), "check alone writes nothing"
    assert sorted(write_docs(root)) == sorted([schema, doc])
    assert write_docs(root, check=True) == []
    assert schema.read_text() == (REPO_ROOT / SCHEMA_DIR / "manifest.schema.json").read_text()


def test_a_job_format_without_its_generated_section_is_refused(tmp_path: Path) -> None:
    root = copy_docs(tmp_path)
    doc = root / JOB_FORMAT
    doc.write_text(doc.read_text().replace("<!-- end generated: job keys -->", ""))
    with pytest.raises(ValueError, match="generated: job keys"):
        write_docs(root, check=True)


def test_the_schemas_name_every_contract() -> None:
    assert set(schemas()) == {"job", "manifest", "events"}
    assert {p.name for p in (REPO_ROOT / SCHEMA_DIR).iterdir()} == {
        "job.schema.json",
        "manifest.schema.json",
        "events.schema.json",
    }


# -- the runner's output models ---------------------------------------------------------------

RUNNER_OUTPUT: list[type[BaseModel]] = [
    contract.Device,
    contract.Validation,
    contract.PipelineEntry,
    contract.ImageTimes,
    contract.ImageEntry,
    contract.Manifest,
    contract.CompiledEvent,
    contract.StartEvent,
    contract.ImageEvent,
    contract.FailedImage,
    contract.FailedEvent,
    contract.DoneEvent,
]


@pytest.mark.parametrize("model", RUNNER_OUTPUT, ids=lambda m: m.__name__)
def test_the_runner_output_models_have_no_defaults(model: type[BaseModel]) -> None:
    """The runner writes every key: a key it leaves out is drift, not a default."""
    optional = [name for name, field in model.model_fields.items() if not field.is_required()]
    assert optional == []


def image_times(index: int = 0) -> dict[str, Any]:
    return {
        "name": f"i{index}", "index": index, "exr": f"i{index}.exr", "png": f"i{index}.png",
        "width": 4, "height": 3, "gpu_ms": 1.5, "gpu_ms_runs": [1.5], "cpu_ms": 2.0,
        "samples": 12, "samples_per_second": 8000.0, "invalid_samples": 0, "capped_rays": 0,
        "nonfinite_pixels": 0, "shader_hash": "ab12",
        "technique": "compute",
    }  # fmt: skip


def manifest() -> dict[str, Any]:
    return {
        "version": 1,
        "runner": "vkvol-runner 0.1.0",
        "device": {
            "index": 0,
            "name": "llvmpipe",
            "type": "cpu",
            "driver_name": "llvmpipe",
            "driver_info": "Mesa 22.3.6",
            "api_version": "1.3.230",
            "vendor_id": 65541,
            "device_id": 0,
        },  # fmt: skip
        "validation": {"enabled": True, "messages": 0},
        "wall_ms": 10.0,
        "repeat": 1,
        "warm_up": False,
        "pipelines": [
            {
                "shader": "ab12",
                "technique": "compute",
                "images": 1,
                "compile_ms": 3.0,
                "cached": False,
                "spirv_bytes": 21824,
                "instructions": 1284,
            },
        ],  # fmt: skip
        "images": [{**image_times(), "defines": {"VKVOL_VOLUME_KIND": "1"}, "metadata": {}}],
        "failed": [],
    }


def errors_of(document: dict[str, Any]) -> list[tuple[Any, ...]]:
    with pytest.raises(ValidationError) as raised:
        Manifest.model_validate(document)
    return [(error["type"], error["loc"]) for error in raised.value.errors()]


def test_a_manifest_reads_as_the_model() -> None:
    parsed = Manifest.model_validate(manifest())
    assert parsed.images[0].samples == 12
    assert parsed.model_dump(mode="json") == manifest()


def test_a_manifest_with_an_unknown_key_is_refused_naming_it() -> None:
    document = manifest()
    document["images"][0]["flip"] = 0.1
    assert errors_of(document) == [("extra_forbidden", ("images", 0, "flip"))]


def test_a_manifest_missing_a_key_is_refused_naming_it() -> None:
    document = manifest()
    del document["device"]["driver_info"]
    assert errors_of(document) == [("missing", ("device", "driver_info"))]


def test_a_manifest_value_out_of_range_is_refused() -> None:
    document = manifest()
    document["images"][0]["gpu_ms"] = -1.0
    assert errors_of(document) == [("greater_than_equal", ("images", 0, "gpu_ms"))]
    document = manifest()
    document["images"][0]["gpu_ms_runs"] = []
    assert errors_of(document) == [("too_short", ("images", 0, "gpu_ms_runs"))]


def test_events_are_told_apart_by_their_event_key() -> None:
    image = parse_event({"event": "image", "images": 1, **image_times()})
    assert isinstance(image, contract.ImageEvent)
    done = parse_event(
        {"event": "done", "manifest": "out/manifest.json", "validation_messages": 0, "wall_ms": 1.0}
    )
    assert isinstance(done, contract.DoneEvent)
    with pytest.raises(ValidationError, match="union_tag_invalid"):
        parse_event({"event": "progress", "images": 1})
    with pytest.raises(ValidationError, match="extra_forbidden"):
        parse_event({"event": "start", "images": 1, "device": "d", "driver": "x", "eta_s": 3})
