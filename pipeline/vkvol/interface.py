"""The ids, enums, sizes and bounds the pipeline shares with the shaders and the runner, read from
the one place they are written: `shaders/include/vkvol_interface.h` (and Perlin's permutation
from `shaders/include/perlin_permutation.h`). No copy of any of them lives in Python.

The header is C and GLSL at once (nvpro's host_device.h pattern); what is read here are its
`#define NAME INTEGER` lines, its `VKVOL_CONST type kName = VALUE;` lines and the permutation
macro's list. Names map to the scene's words by rule: `VKVOL_VOLUME_HOMOGENEOUS_BOX` is the
volume kind "homogeneous-box", `VKVOL_SHAPE_LINEAR_RAMP` the analytic shape "linear-ramp".
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from pathlib import Path

from .paths import repo_root

__all__ = [
    "HEADER",
    "PERMUTATION_HEADER",
    "Interface",
    "InterfaceError",
    "interface",
    "parse_header",
    "perlin_permutation",
]

HEADER = Path("shaders") / "include" / "vkvol_interface.h"
PERMUTATION_HEADER = Path("shaders") / "include" / "perlin_permutation.h"

_DEFINE = re.compile(r"^[ \t]*#[ \t]*define[ \t]+(VKVOL_\w+)[ \t]+(-?\d+)u?\b", re.M)
_CONST = re.compile(
    r"^[ \t]*VKVOL_CONST[ \t]+(uint|int|float)[ \t]+(k\w+)[ \t]*=[ \t]*([-0-9.eE+]+)[uf]?[ \t]*;",
    re.M,
)


class InterfaceError(Exception):
    """The interface header cannot be read, or lacks what the pipeline needs."""


@dataclass(frozen=True)
class Interface:
    defines: dict[str, int]  # VKVOL_NAME -> value, every integer #define
    constants: dict[str, float | int]  # kName -> value, every VKVOL_CONST

    def define(self, name: str) -> int:
        try:
            return self.defines[name]
        except KeyError:
            raise InterfaceError(f"{HEADER}: no #define {name}") from None

    def constant(self, name: str) -> float | int:
        try:
            return self.constants[name]
        except KeyError:
            raise InterfaceError(f"{HEADER}: no VKVOL_CONST {name}") from None

    def _named(self, prefix: str) -> dict[str, int]:
        """`PREFIX_SOME_NAME` defines as {"some-name": value}, in the order of their values."""
        found = {
            name.removeprefix(prefix).lower().replace("_", "-"): value
            for name, value in self.defines.items()
            if name.startswith(prefix)
        }
        return dict(sorted(found.items(), key=lambda item: item[1]))

    @property
    def volume_kinds(self) -> dict[str, int]:
        """The scene's volume kinds and their VKVOL_VOLUME_KIND ids."""
        return self._named("VKVOL_VOLUME_")

    @property
    def analytic_shapes(self) -> dict[str, int]:
        """The analytic volume's shapes and their VKVOL_ANALYTIC_SHAPE ids."""
        return self._named("VKVOL_SHAPE_")

    @property
    def noise_period(self) -> float:
        """The noise lattice's period: coordinates wrap by it without changing the noise."""
        return float(self.constant("kNoisePeriod"))

    @property
    def skip_grid_block(self) -> int:
        """Voxels per cell of the empty-space max grid along each axis."""
        return self.define("VKVOL_SKIP_GRID_BLOCK")

    def limit(self, name: str) -> int:
        """A bound of the job's inputs, `VKVOL_MAX_<NAME>`."""
        return self.define(f"VKVOL_MAX_{name.upper()}")


def parse_header(text: str) -> Interface:
    defines = {name: int(value) for name, value in _DEFINE.findall(text)}
    constants: dict[str, float | int] = {}
    for kind, name, value in _CONST.findall(text):
        constants[name] = float(value) if kind == "float" else int(value)
    return Interface(defines, constants)


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except OSError as error:
        raise InterfaceError(f"cannot read {path}: {error.strerror or error}") from None


def interface(root: Path | None = None) -> Interface:
    """The interface header of the checkout (`root`, default the one this package is in; that
    one is read once)."""
    return _checkout_interface() if root is None else parse_header(_read(root / HEADER))


@functools.cache
def _checkout_interface() -> Interface:
    return parse_header(_read(repo_root() / HEADER))


def perlin_permutation(root: Path | None = None) -> tuple[int, ...]:
    """Perlin's permutation table, from the VKVOL_PERLIN_PERMUTATION macro (the one copy the
    runner uploads to the shaders)."""
    path = (repo_root() if root is None else root) / PERMUTATION_HEADER
    text = _read(path)
    match = re.search(r"^[ \t]*#[ \t]*define[ \t]+VKVOL_PERLIN_PERMUTATION\b(.*)$", text, re.M)
    if match is None:
        raise InterfaceError(f"{path}: no #define VKVOL_PERLIN_PERMUTATION")
    # The macro's body: its line and the continuation lines after it (each ending in "\\").
    lines = [match.group(1)]
    for line in text[match.end() :].splitlines()[1:]:
        if not lines[-1].rstrip().endswith("\\"):
            break
        lines.append(line)
    values = tuple(int(v) for v in re.findall(r"\b\d+\b", " ".join(lines)))
    if sorted(values) != list(range(256)):
        raise InterfaceError(
            f"{path}: VKVOL_PERLIN_PERMUTATION is not a permutation of 0..255 "
            f"({len(values)} numbers)"
        )
    return values
