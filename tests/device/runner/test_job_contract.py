"""The runner's job parser held to the job schema (docs/schema/job.schema.json), key by key, by
the runner itself (`vkvol-runner check --normalized`, no device):

- for every key, each valid value the schema allows at its bounds is accepted and read back as
  written, and each value of the wrong type or out of range is refused with the key's path;
- a key the job leaves out reads as the schema's default;
- the runner knows exactly the schema's keys, table by table (an unknown key is refused).

Cases are generated from the schema, so a key or bound added on one side only fails here.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.paths import REPO_ROOT
from support.runner import run_runner
from vkvol.job.model import FLT_MAX, Job
from vkvol.job.schema import Leaf, leaves, schemas

SCHEMA = schemas()["job"]
SHADERS = REPO_ROOT / "shaders"
# The concrete name of each table entry and list item in the base job.
NAMES = {"images[]": "images[0]", "textures.NAME": "textures.vol", "luts": "luts"}


def base_job(folder: Path) -> dict[str, Any]:
    """A valid job that sets every optional table and name, so every key has a place; the files
    it names exist (their contents do not matter to the parser)."""
    for name in ("vol.raw", "pic.exr", "depth.exr", "background.exr"):
        (folder / name).write_bytes(b"\0" * 32)
    return {
        "version": 2,
        "luts": {"ramp": [[0.0, 0.0, 0.0, 0.0], [1.0, 0.5, 0.25, 1.0]]},
        "textures": {"vol": {"path": "vol.raw", "dims": [2, 2, 2], "type": "f32", "channels": 1}},
        "pictures": {"pic": "pic.exr"},
        "images": [
            {
                "name": "contract",
                "technique": "compute",
                "shader": {
                    "source": str(SHADERS / "techniques" / "march.comp.glsl"),
                    "include_dirs": [str(SHADERS / "include"), str(SHADERS)],
                    "defines": {"VKVOL_VOLUME_KIND": "1"},
                    "include_map": {
                        "vkvol_user_volume.glsl": str(SHADERS / "include" / "volume.glsl")
                    },
                },
                "width": 8,
                "height": 8,
                "camera": {"eye": [0.0, 0.0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0],
                           "fov_y_deg": 40.0},
                "volume": {
                    "bounds_min": [-1.0, -1.0, -1.0], "bounds_max": [1.0, 1.0, 1.0], "density": 1.0,
                    "color": [1.0, 1.0, 1.0], "lut": "ramp", "texture": "vol", "profile": "pic",
                    "noise_texture": "vol", "skip_grid": "vol", "gradients": "vol",
                    "noise_freq": 2.0, "noise_amp": 0.5, "distance_scale": 1.0, "octaves": 4,
                    "time": 0.0, "time_scale": [0.0, 0.0, 0.0], "width": 0.4, "params": [0.5],
                    "explosion": {"start_radius": 0.15, "final_radius": 0.75, "expansion_time": 0.5,
                                  "thickness": 0.4, "cooling_time": 1.2, "fade_time": 6.0},
                },
                "render": {"steps": 8, "mode": "absorption", "background": [1.0, 1.0, 1.0, 1.0],
                           "step_length": 0.01, "early_exit": 1.0, "seed": 0,
                           "reference_step": 0.01, "octave_limit": 1.0, "optical_step": 0.1},
                "lighting": {"direction": [0.0, 1.0, 0.0], "color": [1.0, 1.0, 1.0], "ambient": 0.0,
                             "albedo": 1.0, "shadow_steps": 0, "light_volume": 0},
                "surfaces": {"planes": [[0.0, 1.0, 0.0, 0.5]],
                             "boxes": [[[-0.5, -0.5, -0.5], [0.5, 0.5, 0.5]]]},
                "depth_image": "depth.exr",
                "background_image": "background.exr",
                "metadata": {"scene": "contract"},
            }
        ],
    }  # fmt: skip


def concrete(path: str) -> str:
    for generic, name in NAMES.items():
        path = path.replace(generic, name)
    return path


def parts(path: str) -> list[str | int]:
    """'images[0].volume.bounds_min' -> ['images', 0, 'volume', 'bounds_min']."""
    out: list[str | int] = []
    for piece in path.split("."):
        name, _, index = piece.partition("[")
        out.append(name)
        if index:
            out.append(int(index.rstrip("]")))
    return out


def get(document: Any, path: str) -> Any:
    for key in parts(path):
        document = document[key]
    return document


def put(document: Any, path: str, value: Any) -> None:
    keys = parts(path)
    for key in keys[:-1]:
        document = document[key]
    document[keys[-1]] = value


def drop(document: Any, path: str) -> None:
    keys = parts(path)
    for key in keys[:-1]:
        document = document[key]
    del document[keys[-1]]


# ---------------------------------------------------------------------------------------------
# Values from the schema


def _numeric_values(node: dict[str, Any], base: Any) -> list[Any]:
    integer = node.get("type") == "integer"
    values = []
    for bound in ("minimum", "maximum"):
        if bound in node:
            values.append(node[bound])
    for bound, toward in (("exclusiveMinimum", math.inf), ("exclusiveMaximum", -math.inf)):
        if bound in node:
            values.append(float(np.nextafter(node[bound], toward)))
    if not values:  # unbounded: a value other than the base's
        values = [base + 3 if integer else base + 0.375]
    return values


def valid_values(leaf: Leaf, base: Any) -> list[Any]:
    node = leaf.node
    if "const" in node:
        return [node["const"]]
    if "enum" in node:
        return list(node["enum"])
    kind = node.get("type")
    if kind in ("number", "integer"):
        return _numeric_values(node, base)
    if kind == "boolean":
        return [True, False]
    if kind == "array" and isinstance(base, list) and all(isinstance(x, float) for x in base):
        return [[x + 0.5 for x in base]]  # keeps bounds ordered and directions non-zero
    return [base]  # names, files, tables: the base's own (the parser checks they exist)


def invalid_values(leaf: Leaf, base: Any) -> list[Any]:
    node = leaf.node
    kind = node.get("type")
    values: list[Any] = []
    if "const" in node or "enum" in node:
        values.append("not-a-value")
    if kind in ("number", "integer"):
        values.append("text")
        if kind == "integer":
            values.append(1.5)
        for bound, step in (("minimum", -1), ("maximum", 1)):
            if bound in node:
                span = 1 if kind == "integer" else max(abs(node[bound]), 1.0) * 1e-3
                values.append(node[bound] + step * span)
        for bound in ("exclusiveMinimum", "exclusiveMaximum"):
            if bound in node:
                values.append(node[bound])
    elif kind == "string":
        values.append(1)
        if "pattern" in node:
            values.append(".hidden/name")
    elif kind == "boolean":
        values.append(1)
    elif kind == "array":
        values.append("text")
        if isinstance(base, list) and node.get("minItems") and len(base) >= node["minItems"]:
            values.append(base[: node["minItems"] - 1])
        if isinstance(base, list) and base and "maxItems" in node:
            values.append(base + [base[-1]] * (node["maxItems"] + 1 - len(base)))
    elif kind == "object":
        values.append([1])
    elif "anyOf" in node:  # shader.source: a file or a list of files
        values += [1, []]
    return values


def expected_error_path(path: str) -> str:
    root = parts(path)[0]
    return f"job.{path}" if root == path and root not in ("luts", "textures", "pictures") else path


# ---------------------------------------------------------------------------------------------
# Running the runner's parser on many jobs at once


def check_jobs(runner: Path, folder: Path, jobs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    paths = []
    for number, job in enumerate(jobs):
        path = folder / f"case-{number:04d}.json"
        path.write_text(json.dumps(job))
        paths.append(str(path))
    done = run_runner("check", "--normalized", *paths, runner=runner)
    answers = [json.loads(line) for line in done.stdout.splitlines() if line.strip()]
    assert len(answers) == len(jobs), done.stderr
    return answers


def _cases(base: dict[str, Any]) -> Iterator[tuple[str, str, Any, dict[str, Any]]]:
    for leaf in leaves(SCHEMA):
        path = concrete(leaf.path)
        current = get(base, path)
        for kind, values in (
            ("valid", valid_values(leaf, current)),
            ("invalid", invalid_values(leaf, current)),
        ):
            for value in values:
                job = copy.deepcopy(base)
                put(job, path, value)
                yield kind, path, value, job


# The keys that name files: the runner reads them resolved against the job's folder.
FILE_KEYS = ("source", "include_dirs", "include_map", "path", "pictures", "depth_image",
             "background_image")  # fmt: skip


def resolved(value: Any, folder: Path) -> Any:
    if isinstance(value, str):
        return str(folder / value)  # an absolute path stays as it is
    if isinstance(value, list):
        return [resolved(v, folder) for v in value]
    return {k: resolved(v, folder) for k, v in value.items()}


def as_read(path: str, value: Any, folder: Path) -> Any:
    """What the runner should read for `value` written at `path`."""
    return resolved(value, folder) if parts(path)[-1] in FILE_KEYS else value


def _same(read: Any, written: Any, path: str) -> bool:
    if path.startswith("luts"):  # ramps are kept in fp32
        return read.keys() == written.keys() and all(
            np.array_equal(np.float32(read[k]), np.float32(written[k])) for k in read
        )
    return bool(read == written)


def test_every_key_is_read_as_the_schema_says(runner: Path, tmp_path: Path) -> None:
    base = base_job(tmp_path)
    Job.model_validate(base)  # the base is a valid job by the pipeline's own model
    cases = list(_cases(base))
    answers = check_jobs(runner, tmp_path, [job for *_, job in cases])
    problems = []
    for (kind, path, value, _), answer in zip(cases, answers, strict=True):
        shown = f"{path} = {json.dumps(value)}"
        if kind == "valid":
            if not answer["ok"]:
                problems.append(f"{shown}: refused, but the schema allows it: {answer['error']}")
            elif not _same(get(answer["normalized"], path), as_read(path, value, tmp_path), path):
                read = get(answer["normalized"], path)
                problems.append(f"{shown}: accepted, but read as {json.dumps(read)}")
        elif answer["ok"]:
            problems.append(f"{shown}: accepted, but the schema refuses it")
        elif expected_error_path(path) not in answer["error"]:
            problems.append(f"{shown}: refused without naming the key: {answer['error']}")
    assert len(cases) >= 150, "the schema's keys should make a few cases each"
    assert not problems, f"{len(problems)} of {len(cases)} cases:\n" + "\n".join(problems)


def _defaults(node: dict[str, Any], path: str) -> Iterator[tuple[str, Any]]:
    for leaf in leaves(node):
        default = leaf.node.get("default")
        if default is not None and not isinstance(default, dict):
            yield concrete(leaf.path), default


def test_a_key_left_out_reads_as_its_default(runner: Path, tmp_path: Path) -> None:
    base = base_job(tmp_path)
    jobs, expected = [], []
    for path, default in _defaults(SCHEMA, ""):
        job = copy.deepcopy(base)
        drop(job, path)
        jobs.append(job)
        expected.append((path, default))
    answers = check_jobs(runner, tmp_path, jobs)
    problems = []
    for (path, default), answer in zip(expected, answers, strict=True):
        if not answer["ok"]:
            problems.append(f"{path} left out: refused: {answer['error']}")
        else:
            read = get(answer["normalized"], path)
            if not _same(read, as_read(path, default, tmp_path), path):
                problems.append(f"{path} left out: read as {json.dumps(read)}, default {default}")
    assert len(expected) >= 20, "the schema's defaults should make a case each"
    assert not problems, "\n".join(problems)


def _tables(document: Any, path: str = "") -> Iterator[tuple[str, dict[str, Any]]]:
    """Every object of keys in a job, by concrete path (tables of names excluded)."""
    if isinstance(document, dict):
        if path not in ("luts", "textures", "pictures") and not path.endswith(
            ("defines", "include_map", "metadata")
        ):
            yield path, document
        for key, value in document.items():
            yield from _tables(value, f"{path}.{key}" if path else key)
    elif isinstance(document, list) and document and isinstance(document[0], dict):
        yield from _tables(document[0], f"{path}[0]")


def test_the_runner_knows_exactly_the_schemas_keys(runner: Path, tmp_path: Path) -> None:
    base = base_job(tmp_path)
    (answer,) = check_jobs(runner, tmp_path, [base])
    assert answer["ok"], answer
    normalized = dict(answer["normalized"])
    for path, table in _tables(base):
        read = get(normalized, path) if path else normalized
        assert set(read) == set(table), f"{path or 'job'}: the runner has {sorted(read)}"
    jobs, where = [], []
    for path, _ in _tables(base):
        job = copy.deepcopy(base)
        (get(job, path) if path else job)["bogus"] = 1
        jobs.append(job)
        where.append(f"{path or 'job'}.bogus: unknown key")
    for expected, answer in zip(where, check_jobs(runner, tmp_path, jobs), strict=True):
        assert not answer["ok"] and expected in answer["error"], (expected, answer)


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("images[0].volume.bounds_max", [1.0, -2.0, 1.0], "greater than bounds_min"),
        ("images[0].volume.lut", "no-such-ramp", 'no ramp named "no-such-ramp" in luts'),
        ("images[0].lighting.direction", [0.0, 0.0, 0.0], "must not be zero"),
        ("images[0].lighting.light_volume", 1, "must be 0 (none) or at least 2"),
        ("textures.vol.channels", 3, "3 channels only for f32"),
        ("version", 1, "this runner reads version 2"),
    ],
)
def test_checks_across_keys_are_the_models_too(
    runner: Path, tmp_path: Path, path: str, value: Any, message: str
) -> None:
    """What the schema cannot say, the model and the runner both refuse."""
    job = base_job(tmp_path)
    if path == "textures.vol.channels":
        job["textures"]["vol"]["type"] = "u8"
    put(job, path, value)
    (answer,) = check_jobs(runner, tmp_path, [job])
    assert not answer["ok"] and message in answer["error"], answer
    with pytest.raises(ValueError):
        Job.model_validate(job)


def test_the_schemas_bounds_are_the_interface_headers() -> None:
    from vkvol.interface import interface

    limits = interface()
    render = SCHEMA["$defs"]["Render"]["properties"]
    assert render["steps"]["maximum"] == limits.limit("steps")
    image = SCHEMA["$defs"]["Image"]["properties"]
    assert image["width"]["maximum"] == limits.limit("image_size")
    volume = SCHEMA["$defs"]["Volume"]["properties"]
    assert volume["density"]["maximum"] == FLT_MAX
    assert volume["octaves"]["maximum"] == limits.limit("octaves")
