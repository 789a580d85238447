"""The volume functions of shaders/volumes/ in fp64: extinction (N,) and emitted colour (N, 3)
at world points, each function named for the GLSL it mirrors. `VolumeAssets` holds what the
textured kinds read (their baked or loaded arrays)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..interface import interface
from .filters import ramp, read_lut, sample_linear
from .noise import turbulence

Array = npt.NDArray[np.float64]
Sample = tuple[Array, Array]  # extinction (N,), emitted colour (N, 3)


@dataclass
class VolumeAssets:
    noise: Array | None = None  # the flame's tileable noise, (D, H, W)
    profile: Array | None = None  # the flame's cross-section, (H, W, 4)
    voxels: Array | None = None  # a texture volume's, (D, H, W), u8 and u16 scaled to [0, 1]
    ramp: Array | None = None  # its baked transfer function, (LUT_SIZE, 4)
    bounds: Array | None = None  # (2, 3): the texture's bounds (an OpenVDB file's own)
    gradients: Array | None = None  # its baked gradients (D, H, W, 3), when lit through them


def box_coordinates(points: Array, lo: Array, hi: Array) -> Array:
    """`vkvol_box_coordinates` (volume.glsl): the box mapped to [-1, 1]^3."""
    return (points - (lo + hi) / 2) / ((hi - lo) / 2)


def noise_offset(time: float, time_scale: Any) -> Array:
    """time * time_scale wrapped by the noise period in fp64, as the runner packs it
    (runner/src/render_request.cpp); the noise is periodic, so the wrap changes nothing."""
    period = interface().noise_period
    return np.mod(time * np.array(time_scale, dtype=np.float64), period)


def fireball(volume: Any, p: Array, offset: Array) -> Sample:
    """volumes/fireball.glsl: the distance from the centre, displaced by turbulence, through the
    gradient (Green, "Fireball Code")."""
    distance = np.linalg.norm(p, axis=1) + (
        turbulence(p * volume.noise_freq, offset, volume.octaves) * volume.noise_amp
    )
    rgba = ramp(volume.gradient, distance * volume.distance_scale)
    return volume.density * rgba[:, 3], rgba[:, :3]


def explosion(volume: Any, p: Array, offset: Array) -> Sample:
    """volumes/explosion.glsl: a displaced shell that expands, cools and fades with time."""
    t = volume.time
    radius = volume.final_radius + (volume.start_radius - volume.final_radius) * math.exp(
        -t / volume.expansion_time
    )
    displacement = turbulence(p * volume.noise_freq, offset, volume.octaves) * volume.noise_amp
    d = np.linalg.norm(p, axis=1) - radius + displacement
    occupancy = np.clip(-d / volume.thickness, 0.0, 1.0)
    temperature = occupancy * math.exp(-t / volume.cooling_time)
    rgba = ramp(volume.gradient, 1.0 - temperature)
    fade = math.exp(-t / volume.fade_time)
    return volume.density * occupancy * fade * rgba[:, 3], rgba[:, :3]


def texture_turbulence(noise: Array, p: Array, octaves: int) -> Array:
    """`vkvol_texture_turbulence` (volumes/flame.glsl): turbulence from the tileable texture."""
    total = np.zeros(len(p))
    scale = 1.0
    for _ in range(octaves):
        total += np.abs(sample_linear(noise, p * scale, repeat=True)) / scale
        scale *= 2.0
    return total


def flame(volume: Any, p: Array, offset: Array, assets: VolumeAssets) -> Sample:
    """volumes/flame.glsl: the profile revolved around the vertical axis, its look-up height
    perturbed by the texture's turbulence (the talk's flame, after Yury Uralsky)."""
    assert assets.noise is not None and assets.profile is not None
    q = p * volume.noise_freq + offset
    height = 0.5 * (p[:, 1] + 1.0) + texture_turbulence(assets.noise, q, volume.octaves) * (
        volume.noise_amp
    )
    uv = np.stack([np.hypot(p[:, 0], p[:, 2]), 1.0 - height], axis=1)
    rgba = sample_linear(assets.profile, uv, repeat=False)
    return volume.density * rgba[:, 3], rgba[:, :3]


def texture(volume: Any, points: Array, lo: Array, hi: Array, assets: VolumeAssets) -> Sample:
    """volumes/texture.glsl: normalised coordinates across the bounds, trilinear, clamped to the
    edge voxels; the value through the ramp, or times the emission colour."""
    assert assets.voxels is not None
    value = sample_linear(assets.voxels, (points - lo) / (hi - lo), repeat=False)
    if assets.ramp is None:
        colour = np.broadcast_to(np.array(volume.emission, dtype=np.float64), (len(value), 3))
        return volume.density * value, colour
    rgba = read_lut(assets.ramp, value)
    return volume.density * rgba[:, 3], rgba[:, :3]


def diffuse(
    points: Array, towards_light: Array, lo: Array, hi: Array, assets: VolumeAssets
) -> Array:
    """`vkvol_diffuse` (volumes/texture.glsl): Lambert's term of the baked gradient, filtered
    like the density, as the normal (1 where the gradient vanishes: no surface there)."""
    assert assets.gradients is not None
    g = sample_linear(assets.gradients, (points - lo) / (hi - lo), repeat=False)
    length_squared = np.sum(g * g, axis=1)
    flat = length_squared < 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        lambert = np.maximum(-(g @ towards_light) / np.sqrt(length_squared), 0.0)
    return np.where(flat, 1.0, lambert)


def homogeneous(volume: Any, points: Array) -> Sample:
    """volumes/homogeneous_box.glsl: the density and colour everywhere in the box."""
    colour = np.broadcast_to(np.array(volume.color, dtype=np.float64), (len(points), 3))
    return np.full(len(points), float(volume.density)), colour


def analytic(volume: Any, u: Array) -> Sample:
    """volumes/analytic.glsl: density times the shape s(u) in box coordinates u."""
    x = u[:, 0]
    if volume.shape == "sphere":
        s = (np.sum(u * u, axis=1) <= 1.0).astype(np.float64)
    elif volume.shape == "linear-ramp":
        s = 0.5 * (1.0 + x)
    elif volume.shape == "quadratic-ramp":
        s = x * x
    elif volume.shape == "gaussian":
        s = np.exp(-np.sum(u * u, axis=1) / (2.0 * volume.width**2))
    elif volume.shape == "step-edge":
        s = (x > 0.0).astype(np.float64)
    else:
        raise ValueError(f"volume.shape = {volume.shape!r}: not ported to fp64")
    colour = np.broadcast_to(np.array(volume.color, dtype=np.float64), (len(u), 3))
    return volume.density * s, colour


def bounds_of(volume: Any, assets: VolumeAssets) -> tuple[Array, Array]:
    corners = assets.bounds if assets.bounds is not None else volume.bounds
    lo, hi = (np.array(c, dtype=np.float64) for c in corners)
    return lo, hi


def volume_samples(volume: Any, points: Array, assets: VolumeAssets) -> Sample:
    """`vkvol_volume` (volume.glsl) of a built-in volume at world points (N, 3)."""
    lo, hi = bounds_of(volume, assets)
    if volume.kind == "texture":
        return texture(volume, points, lo, hi, assets)
    if volume.kind == "homogeneous-box":
        return homogeneous(volume, points)
    p = box_coordinates(points, lo, hi)
    if volume.kind == "analytic":
        return analytic(volume, p)
    offset = noise_offset(volume.time, volume.time_scale)
    if volume.kind == "fireball":
        return fireball(volume, p, offset)
    if volume.kind == "explosion":
        return explosion(volume, p, offset)
    if volume.kind == "flame":
        return flame(volume, p, offset, assets)
    raise ValueError(f"volume.kind = {volume.kind!r}: not ported to fp64")
