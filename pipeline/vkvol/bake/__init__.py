"""`vkvol bake`: a scene's assets, precomputed on the host and stored content-addressed.

The talk's "Future Work" for static volumes: precalculate gradients (lighting) and store them in
RGB; a coarse maximum-density grid lets a marcher skip empty space; a tileable noise texture is
the talk's "noise stored in a 3D texture"; a flame without a profile image gets a procedural
teardrop profile (the talk's flame "cross-section" texture). Each asset is a little-endian raw
file, x fastest (the profile: an RGBA float EXR), its name `<kind>-<16 hex of the sha256 of its
inputs and parameters>.<raw|exr>`, written atomically (temporary file, then rename); a file that
already exists is the asset and is not recomputed. `DIR/bake.json` lists the assets of every scene
baked into DIR, under `scenes` keyed by the scene file and its --set overrides: kind, file,
dims, dtype, channels and what each was made from. `vkvol render` bakes a flame's assets the same
way into `DIR/assets/`, so that a second render reuses them.

Array conventions: a volume of dims [x, y, z] is a numpy array of shape (z, y, x), so that its
C-order bytes are x fastest.
"""

from __future__ import annotations

import importlib
from typing import Any

# Each name and the submodule that defines it, imported on first use: the command line names
# BakeError without loading numpy and the bakers, which only scenes with assets need.
_EXPORTS = {
    "MAX_GRID_APRON": "grids",
    "MAX_GRID_BLOCK": "grids",
    "gradients": "grids",
    "max_grid": "grids",
    "max_grid_dims": "grids",
    "NOISE_CELLS": "noise",
    "NOISE_SIZE": "noise",
    "check_noise_parameters": "noise",
    "noise_coordinates": "noise",
    "noise_texture": "noise",
    "PROFILE_HEIGHT": "profile",
    "PROFILE_WIDTH": "profile",
    "flame_profile": "profile",
    "FlameAssets": "scene",
    "bake_scene": "scene",
    "flame_assets": "scene",
    "BAKE_VERSION": "store",
    "MANIFEST_NAME": "store",
    "Asset": "store",
    "BakeError": "store",
    "BakeResult": "store",
    "asset_digest": "store",
    "asset_file_name": "store",
}

# The names above (tests/unit/bake/test_package.py checks that the two agree).
__all__ = [
    "BAKE_VERSION",
    "MANIFEST_NAME",
    "MAX_GRID_APRON",
    "MAX_GRID_BLOCK",
    "NOISE_CELLS",
    "NOISE_SIZE",
    "PROFILE_HEIGHT",
    "PROFILE_WIDTH",
    "Asset",
    "BakeError",
    "BakeResult",
    "FlameAssets",
    "asset_digest",
    "asset_file_name",
    "bake_scene",
    "check_noise_parameters",
    "flame_assets",
    "flame_profile",
    "gradients",
    "max_grid",
    "max_grid_dims",
    "noise_coordinates",
    "noise_texture",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value  # the next look-up is a plain attribute
    return value
