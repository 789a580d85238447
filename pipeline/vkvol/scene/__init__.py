"""The TOML scene schema: what a user writes, checked at the edge before anything else runs.

A scene has the tables `[camera]`, `[image]`, `[volume]` (a union on `kind`), `[render]` and the
optional `[lighting]`, `[geometry]` and `[sweep]`. Every model forbids unknown keys and is strict
(no "3" for 3, no true for 1.0), so that a typo or a wrong type is an error that names the dotted
key, never a silently ignored value. The files a scene names (a user volume's `source`, a texture
volume's `file`, a flame's `profile`, the geometry's depth and background images) are resolved
against the scene file's folder and must exist; the validated scene holds their absolute paths.

- `fields`: the field types (vectors, bounds, files, gradients) and the bounds they check
- `gradients`: the default colour ramps
- `volumes`: the seven volume kinds; `tables`: camera, image, render, lighting, geometry
- `sweep_table`: `[sweep]`; `model`: the scene and its cross-table checks
- `overrides`: `--set`; `errors`: one line per problem; `load`: reading a file (`SceneFile`:
  read once for a sweep's many variants)
"""

from .errors import SceneError
from .fields import VOLUME_FILE_SUFFIXES
from .gradients import DEFAULT_EXPLOSION_GRADIENT, DEFAULT_FIRE_GRADIENT, DEFAULT_FLAME_GRADIENT
from .load import SceneFile, load_scene, parse_scene, read_scene
from .model import Scene
from .overrides import apply_overrides, parse_override
from .sweep_table import SWEEP_METRICS, SWEEP_REFERENCES, Sweep
from .tables import TECHNIQUES, Camera, Geometry, Image, Lighting, Render
from .volumes import (
    VOLUME_KINDS,
    AnalyticVolume,
    Explosion,
    Fireball,
    Flame,
    HomogeneousBox,
    TextureVolume,
    UserVolume,
    Volume,
)

__all__ = [
    "DEFAULT_EXPLOSION_GRADIENT",
    "DEFAULT_FIRE_GRADIENT",
    "DEFAULT_FLAME_GRADIENT",
    "SWEEP_METRICS",
    "SWEEP_REFERENCES",
    "TECHNIQUES",
    "VOLUME_FILE_SUFFIXES",
    "VOLUME_KINDS",
    "AnalyticVolume",
    "Camera",
    "Explosion",
    "Fireball",
    "Flame",
    "Geometry",
    "HomogeneousBox",
    "Image",
    "Lighting",
    "Render",
    "Scene",
    "SceneError",
    "SceneFile",
    "Sweep",
    "TextureVolume",
    "UserVolume",
    "Volume",
    "apply_overrides",
    "load_scene",
    "parse_override",
    "parse_scene",
    "read_scene",
]
