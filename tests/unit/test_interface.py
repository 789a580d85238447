"""`vkvol.interface`: the ids, shapes, bounds and constants the pipeline reads from
shaders/include/vkvol_interface.h (and Perlin's permutation from perlin_permutation.h), held to
the header as this test reads it with its own patterns, and to the scene schema that uses them:
a value one past a bound is refused, naming the bound."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, get_args

import numpy as np
import pytest
from support.paths import REPO_ROOT, SHADERS
from support.scenes import ORIGIN, box_raw, fireball_raw, only_problem, user_raw
from vkvol.bake import MAX_GRID_BLOCK
from vkvol.interface import InterfaceError, interface, parse_header, perlin_permutation
from vkvol.scene import VOLUME_KINDS, AnalyticVolume, parse_scene

HEADER = (SHADERS / "include" / "vkvol_interface.h").read_text(encoding="utf-8")


def header_defines(prefix: str) -> dict[str, int]:
    """`#define PREFIX_NAME 7` lines as {"name": 7} (lower case, `_` as `-`), in header order."""
    return {
        name.lower().replace("_", "-"): int(value)
        for name, value in re.findall(rf"^#define {prefix}(\w+) (\d+)\b", HEADER, re.M)
    }


def test_permutation_is_read_from_the_shader_header() -> None:
    perm = np.array(perlin_permutation())
    assert perm.shape == (256,) and sorted(perm.tolist()) == list(range(256))
    assert perm[:4].tolist() == [151, 160, 137, 91]  # Perlin's table starts so
    header = (REPO_ROOT / "shaders" / "include" / "perlin_permutation.h").read_text()
    assert ", ".join(map(str, perm[:16].tolist())) in header


def test_permutation_parser_follows_the_macro(tmp_path: Path) -> None:
    header = tmp_path / "shaders" / "include" / "perlin_permutation.h"
    header.parent.mkdir(parents=True)
    values = list(range(255, -1, -1))
    rows = [", ".join(map(str, values[i : i + 100])) for i in range(0, 256, 100)]
    header.write_text(
        "// 2 numbers in a comment\n#define VKVOL_PERLIN_PERMUTATION \\\n"
        + ", \\\n".join(rows)
        + "\n#define OTHER 1, 2, 3\n"
    )
    assert list(perlin_permutation(tmp_path)) == values
    header.write_text("#define VKVOL_PERLIN_PERMUTATION 1, 2, 3\n")
    with pytest.raises(InterfaceError, match="not a permutation of 0..255"):
        perlin_permutation(tmp_path)
    header.write_text("// nothing\n")
    with pytest.raises(InterfaceError, match="no #define VKVOL_PERLIN_PERMUTATION"):
        perlin_permutation(tmp_path)


def test_the_volume_kinds_are_the_headers() -> None:
    kinds = header_defines("VKVOL_VOLUME_")
    assert len(kinds) == 7 and sorted(kinds.values()) == list(range(1, 8))
    assert interface().volume_kinds == kinds
    assert list(interface().volume_kinds) == list(kinds), "in the order of their ids"
    assert set(VOLUME_KINDS) == set(kinds), "the scene's kinds are the shaders' kinds"


def test_the_analytic_shapes_are_the_headers() -> None:
    shapes = header_defines("VKVOL_SHAPE_")
    assert set(shapes) == {"sphere", "linear-ramp", "quadratic-ramp", "gaussian", "step-edge"}
    assert interface().analytic_shapes == shapes
    scene_shapes = get_args(AnalyticVolume.model_fields["shape"].annotation)
    assert set(scene_shapes) == set(shapes)


def test_the_constants_are_the_headers() -> None:
    (period,) = re.findall(r"VKVOL_CONST float kNoisePeriod = ([0-9.]+);", HEADER)
    assert interface().noise_period == float(period) == 256.0
    (block,) = re.findall(r"^#define VKVOL_SKIP_GRID_BLOCK (\d+)", HEADER, re.M)
    # The runner and march.glsl map skip-grid cells by VKVOL_SKIP_GRID_BLOCK voxels: the baker's
    # max grid uses the same block.
    assert interface().skip_grid_block == int(block) == MAX_GRID_BLOCK


# Each VKVOL_MAX_* bound, where the scene schema uses it, with a raw scene at the bound.
def _steps(value: int) -> dict[str, Any]:
    raw = box_raw()
    raw["render"]["steps"] = value
    return raw


def _width(value: int) -> dict[str, Any]:
    raw = box_raw()
    raw["image"]["width"] = value
    return raw


def _shadow_steps(value: int) -> dict[str, Any]:
    raw = box_raw()
    raw["lighting"] = {"direction": [0, 1, 0], "shadow_steps": value}
    return raw


def _octaves(value: int) -> dict[str, Any]:
    raw = fireball_raw()
    raw["volume"]["octaves"] = value
    return raw


def _user_params(value: int) -> dict[str, Any]:
    raw = user_raw()
    raw["volume"]["params"] = [0.5] * value
    return raw


@pytest.mark.parametrize(
    ("name", "raw", "key", "message"),
    [
        ("steps", _steps, "render.steps", "must be <= {limit}"),
        ("image_size", _width, "image.width", "must be <= {limit}"),
        ("shadow_steps", _shadow_steps, "lighting.shadow_steps", "must be <= {limit}"),
        ("octaves", _octaves, "volume.octaves", "must be <= {limit}"),
        ("user_params", _user_params, "volume.params", "takes at most {limit} items"),
    ],
    ids=lambda value: value if isinstance(value, str) else None,
)
def test_a_value_past_a_headers_bound_is_refused_naming_it(
    name: str, raw: Any, key: str, message: str
) -> None:
    (limit,) = re.findall(rf"^#define VKVOL_MAX_{name.upper()} (\d+)\b", HEADER, re.M)
    limit = int(limit)
    assert interface().limit(name) == limit
    parse_scene(raw(limit), ORIGIN)  # the bound itself is fine
    line = only_problem(raw(limit + 1))
    assert line.startswith(f"{ORIGIN}: {key} = "), line
    assert message.format(limit=limit) in line, line


def test_the_header_parser_reads_defines_and_constants() -> None:
    parsed = parse_header(
        "#define VKVOL_VOLUME_A_B 3\n  #  define VKVOL_X 4u\n#define OTHER 5\n"
        "VKVOL_CONST float kHalf = 0.5;\nVKVOL_CONST uint kCount = 7u;\n"
    )
    assert parsed.defines == {"VKVOL_VOLUME_A_B": 3, "VKVOL_X": 4}
    assert parsed.constants == {"kHalf": 0.5, "kCount": 7}
    assert parsed.volume_kinds == {"a-b": 3}
    with pytest.raises(InterfaceError, match="no #define VKVOL_MAX_STEPS"):
        parsed.limit("steps")
    with pytest.raises(InterfaceError, match="no VKVOL_CONST kNoisePeriod"):
        _ = parsed.noise_period


def test_interface_reads_another_checkouts_header(tmp_path: Path) -> None:
    header = tmp_path / "shaders" / "include" / "vkvol_interface.h"
    header.parent.mkdir(parents=True)
    header.write_text("#define VKVOL_SKIP_GRID_BLOCK 4\n")
    assert interface(tmp_path).skip_grid_block == 4
    assert interface().skip_grid_block == int(re.findall(r"GRID_BLOCK (\d+)", HEADER)[0])
    with pytest.raises(InterfaceError, match="cannot read"):
        interface(tmp_path / "nowhere")
