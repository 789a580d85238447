"""Opaque scene geometry in fp64, as the shaders have it (`vkvol_surface_distance` and
`vkvol_background`, shaders/include/march.glsl): each eye ray ends at the first analytic plane or
box it meets, or at the view depth of a depth image, and the volume composites over a
background image. Shadow rays do not see the geometry (the shaders' do not either).

The images are read as the runner reads them (`read_picture`, runner/src/image_io.cpp): the
first channels as floats, alpha 1 where there is none. Only EXR files are read here: an EXR's
RGBA or RGB layers, or its one channel (a depth image such as "Z"); anything else is refused by
`unreadable` with what it is, and the sweep falls back to a converged render."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import OpenEXR

from ..files import read_rgba
from .slab import intersect_box

__all__ = [
    "Surfaces",
    "read_picture",
    "scene_geometry",
    "scene_unreadable",
    "surface_distance",
    "unreadable",
]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Surfaces:
    """What ends the eye rays: planes [nx, ny, nz, d] (n.p + d > 0 on the free side), boxes
    [[x0, y0, z0], [x1, y1, z1]], and a depth image (H, W) of view depth, 0 where none."""

    planes: list[list[float]]
    boxes: list[list[list[float]]]
    depth: Array | None = None


def _channels(path: Path) -> list[str]:
    """An EXR's channel names, from its header alone."""
    with OpenEXR.File(str(path), header_only=True) as exr:
        return [channel.name for channel in exr.header()["channels"]]


def unreadable(path: Path) -> str | None:
    """Why the fp64 integrator cannot read an image the runner reads, or None."""
    if path.suffix.lower() != ".exr":
        return "the fp64 integrator reads EXR images only"
    try:
        names = set(_channels(path))
    except (OSError, RuntimeError, KeyError) as problem:  # the runner names it when it reads it
        return f"cannot be read as an EXR ({problem})"
    if {"R", "G", "B"} <= names or len(names) == 1:
        return None
    return "the fp64 integrator reads RGBA, RGB or one-channel EXRs only"


def read_picture(path: Path) -> Array:
    """An EXR as the runner reads it, (H, W, 4) in fp64: RGBA, RGB with alpha 1, or one
    channel as R (G and B 0, alpha 1). Its size is the image's: the scene checks that."""
    names = _channels(path)
    if len(names) != 1 or names[0] in ("R", "G", "B"):
        return read_rgba(path).astype(np.float64)
    with OpenEXR.File(str(path)) as exr:
        value = np.asarray(exr.channels()[names[0]].pixels, dtype=np.float64)
    picture = np.zeros((*value.shape[:2], 4))
    picture[..., 0] = value.reshape(value.shape[:2])
    picture[..., 3] = 1.0
    return picture


def surface_distance(surfaces: Surfaces, eye: Array, dirs: Array, forward: Array) -> Array:
    """The distance along each ray (dirs (..., 3), unit) to the first opaque surface in front
    of the eye; inf where nothing is in the way, 0 where the eye is inside a solid."""
    t = np.full(dirs.shape[:-1], np.inf)
    for *normal, offset in surfaces.planes:
        n = np.asarray(normal, dtype=np.float64)
        if not n @ n:
            continue
        side = n @ eye + offset  # > 0 on the free side
        if side <= 0:
            t[...] = 0.0  # the eye is inside the solid
            continue
        rate = dirs @ n
        with np.errstate(divide="ignore"):
            t = np.where(rate < 0, np.minimum(t, side / -rate), t)
    for lo, hi in surfaces.boxes:
        hit, t_near, _ = intersect_box(eye, dirs, lo, hi)
        t = np.where(hit, np.minimum(t, t_near), t)
    if surfaces.depth is not None:
        # View depth (along the view direction), as a game's linear depth buffer holds it.
        cos_angle = dirs @ forward
        ahead = (surfaces.depth > 0) & (cos_angle > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(ahead, np.minimum(t, surfaces.depth / cos_angle), t)
    return t


def scene_unreadable(scene: Any) -> str | None:
    """Why the fp64 code cannot read one of the scene's [geometry] images, or None."""
    geometry = scene.geometry
    if geometry is None:
        return None
    for key in ("depth_image", "background_image"):
        path = getattr(geometry, key)
        if path is not None and (why := unreadable(Path(path))) is not None:
            return f"geometry.{key} = {path.name}: {why}"
    return None


def scene_geometry(scene: Any) -> tuple[Surfaces | None, Array | None]:
    """The scene's [geometry] as the fp64 code takes it: what ends the eye rays (None when
    nothing does) and the background image (None when there is none)."""
    geometry = scene.geometry
    if geometry is None:
        return None, None
    depth = None
    if geometry.depth_image is not None:
        depth = read_picture(Path(geometry.depth_image))[..., 0]
    backdrop = None
    if geometry.background_image is not None:
        backdrop = read_picture(Path(geometry.background_image))
    surfaces = None
    if geometry.planes or geometry.boxes or depth is not None:
        surfaces = Surfaces(
            [list(p) for p in geometry.planes],
            [[list(c) for c in b] for b in geometry.boxes],
            depth,
        )
    return surfaces, backdrop
