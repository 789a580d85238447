"""A tree's `vkvol.toml`: which of its shader files to compile, with which include folders and
defines, and the permutations (a define matrix) that make one file stand for many modules.

    [validate]
    files = ["techniques/*.glsl"]     # globs below this file's folder (default: every stage file)
    include = ["include", "."]        # include folders, relative to this file's folder
    defines = { QUALITY = 2 }         # for every module
    target_env = "vulkan1.2"          # unless --target-env says otherwise
    interface = true                  # hold each module to vkvol_interface.h (vkvol's shaders),
                                      # or a [validate.interface] table: the tree's own
                                      # (vkvol.validate.contract)

    [[validate.permutations]]
    files = ["techniques/*.glsl"]     # the files this matrix applies to
    matrix = { KIND = [1, 2, 4] }     # one module per combination (the grid product)

A file no permutation names is one module; one that several name gets each matrix's modules.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from pathlib import Path
from typing import Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .contract import InterfaceContract
from .discover import DiscoverError, stage_files

__all__ = [
    "CONFIG_NAME",
    "MAX_PERMUTATIONS",
    "Module",
    "ValidateConfig",
    "load_config",
    "modules",
    "parse_defines",
    "plain_modules",
    "read_model",
]

M = TypeVar("M", bound=BaseModel)
CONFIG_NAME = "vkvol.toml"
# The most modules one permutation table may make of a file: a bound that names itself.
MAX_PERMUTATIONS = 4096
Scalar = str | int | float | bool


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Permutation(_Strict):
    files: list[str] = Field(min_length=1)
    matrix: dict[str, list[Scalar]] = Field(min_length=1)


class ValidateTable(_Strict):
    files: list[str] = Field(default_factory=lambda: ["**/*"])
    include: list[str] = Field(default_factory=list)
    defines: dict[str, Scalar] = Field(default_factory=dict)
    target_env: Literal["vulkan1.0", "vulkan1.1", "vulkan1.2", "vulkan1.3"] | None = None
    interface: bool | InterfaceContract = False
    permutations: list[Permutation] = Field(default_factory=list)


class ValidateConfig(_Strict):
    validate_: ValidateTable = Field(default_factory=ValidateTable, alias="validate")


class Module(BaseModel):
    """One compile: a file, its defines and its include folders."""

    file: Path
    defines: dict[str, str]
    include_dirs: list[Path]
    interface: bool = False  # reflected and held to vkvol_interface.h
    contract: InterfaceContract | None = None  # the tree's own interface, to hold it to
    contract_file: Path | None = None  # the vkvol.toml that declares it


def _text(value: Scalar) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    return str(value)


def parse_defines(defines: list[str]) -> dict[str, str]:
    """-D NAME=VALUE (or NAME, which is NAME=1) as a mapping."""
    parsed = {}
    for define in defines:
        name, _, value = define.partition("=")
        parsed[name] = value or "1"
    return parsed


def plain_modules(
    files: list[Path], includes: list[Path], defines: list[str], interface: bool = False
) -> list[Module]:
    """One module per file of a tree with no `vkvol.toml`, with the command line's -I and -D."""
    common = parse_defines(defines)
    return [
        Module(file=f, defines=common, include_dirs=list(includes), interface=interface)
        for f in files
    ]


def read_model(path: Path, model: type[M]) -> M:
    """A TOML file read as `model`; DiscoverError naming the file and each key that is wrong."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise DiscoverError(f"{path}: cannot read: {error.strerror or error}") from None
    except tomllib.TOMLDecodeError as error:
        raise DiscoverError(f"{path}: {error}") from None
    try:
        return model.model_validate(data)
    except ValidationError as error:
        problems = [
            f"{path}: {'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in error.errors()
        ]
        raise DiscoverError("\n".join(problems)) from None


def load_config(path: Path) -> ValidateConfig:
    """The `vkvol.toml` at `path`; DiscoverError naming the file and key when it is wrong."""
    return read_model(path, ValidateConfig)


def modules(
    config_path: Path,
    config: ValidateConfig,
    includes: list[Path],
    defines: list[str],
    interface: bool = False,
) -> list[Module]:
    """Every module that `config` (the tree's `vkvol.toml`, read from `config_path`) makes,
    the command line's -I and -D added to each (and its interface check, when the table or
    `interface` asks for it)."""
    table = config.validate_
    root = config_path.parent
    include_dirs = [*(root / d for d in table.include), *includes]
    common = {name: _text(value) for name, value in table.defines.items()}
    common.update(parse_defines(defines))
    files = stage_files(root, table.files)
    if not files:
        raise DiscoverError(f"{config_path}: validate.files matches no shader file")
    contract = table.interface if isinstance(table.interface, InterfaceContract) else None
    checked = interface or table.interface is True
    own = {"contract": contract, "contract_file": config_path if contract else None}
    made: list[Module] = []
    permuted: set[Path] = set()
    for index, permutation in enumerate(table.permutations):
        names = list(permutation.matrix)
        count = math.prod(len(values) for values in permutation.matrix.values())
        if count > MAX_PERMUTATIONS:
            raise DiscoverError(
                f"{config_path}: validate.permutations[{index}] makes {count} modules of each "
                f"file, over the limit of {MAX_PERMUTATIONS} (MAX_PERMUTATIONS)"
            )
        targets = [f for f in stage_files(root, permutation.files) if f in files]
        for file in targets:
            permuted.add(file)
            for combination in itertools.product(*permutation.matrix.values()):
                chosen = {**common, **dict(zip(names, map(_text, combination), strict=True))}
                made.append(
                    Module(
                        file=file, defines=chosen, include_dirs=include_dirs, interface=checked,
                        **own,
                    )
                )  # fmt: skip
    plain = [f for f in files if f not in permuted]
    made += [
        Module(file=f, defines=common, include_dirs=include_dirs, interface=checked, **own)
        for f in plain
    ]
    return sorted(made, key=lambda m: (str(m.file), sorted(m.defines.items())))
