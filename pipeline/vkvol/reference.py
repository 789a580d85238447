"""Closed-form reference images (issue #4): for the homogeneous box and the analytic media, the
exact image in fp64 from the scene conventions alone (pixel centres, row 0 at the top, the
pinhole camera), for `vkvol reference SCENE --out DIR` and the accuracy tests."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import OpenEXR

from .scene import AnalyticVolume, HomogeneousBox, Scene

Array = npt.NDArray[np.float64]
_erf = np.frompyfunc(math.erf, 1, 1)


class NoClosedFormError(ValueError):
    """The scene has no closed form here."""


def camera_rays(scene: Scene) -> tuple[Array, Array]:
    """The eye and the unit ray direction of every pixel, (H, W, 3), in fp64."""
    camera, width, height = scene.camera, scene.image.width, scene.image.height
    eye = np.array(camera.eye, dtype=np.float64)
    forward = np.array(camera.target) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.array(camera.up, dtype=np.float64))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_half = math.tan(math.radians(camera.fov_y_deg) / 2)
    i, j = np.meshgrid(np.arange(width), np.arange(height))
    u = (i + 0.5) / width
    v = (j + 0.5) / height
    d = (
        forward
        + ((2 * u - 1) * tan_half * width / height)[..., None] * right
        + ((1 - 2 * v) * tan_half)[..., None] * up
    )
    return eye, d / np.linalg.norm(d, axis=-1, keepdims=True)


def box_interval(eye: Array, d: Array, lo: Array, hi: Array) -> tuple[Array, Array]:
    """[t_near, t_far] of each ray in the closed box, t_near >= 0; t_far < t_near: a miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - eye) / d
        t1 = (hi - eye) / d
    t0 = np.where(d == 0, np.where((eye >= lo) & (eye <= hi), -np.inf, np.inf), t0)
    t1 = np.where(d == 0, np.where((eye >= lo) & (eye <= hi), np.inf, -np.inf), t1)
    t_near = np.maximum(np.minimum(t0, t1).max(-1), 0.0)
    t_far = np.maximum(t0, t1).min(-1)
    return t_near, t_far


def optical_depth(scene: Scene) -> Array:
    """tau per pixel in closed form, (H, W)."""
    volume = scene.volume
    if not isinstance(volume, HomogeneousBox | AnalyticVolume):
        raise NoClosedFormError(
            f"volume.kind = {volume.kind!r}: closed forms exist for homogeneous-box and analytic"
        )
    lo, hi = (np.array(corner, dtype=np.float64) for corner in volume.bounds)
    eye, d = camera_rays(scene)
    t0, t1 = box_interval(eye, d, lo, hi)
    hit = t1 > t0
    t1 = np.where(hit, t1, t0)
    sigma = volume.density
    if isinstance(volume, HomogeneousBox):
        return sigma * (t1 - t0)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    start = (eye - centre) / half  # box coordinates u(t) = start + t * rate
    rate = d / half
    ux0, vx = start[0], rate[..., 0]
    shape = volume.shape
    if shape == "linear-ramp":
        return sigma / 2 * ((1 + ux0) * (t1 - t0) + vx * (t1**2 - t0**2) / 2)
    if shape == "quadratic-ramp":
        return sigma * (
            ux0**2 * (t1 - t0) + ux0 * vx * (t1**2 - t0**2) + vx**2 * (t1**3 - t0**3) / 3
        )
    if shape == "step-edge":
        with np.errstate(divide="ignore", invalid="ignore"):
            crossing = -ux0 / vx
        a = np.where(vx > 0, np.maximum(t0, crossing), t0)
        b = np.where(vx < 0, np.minimum(t1, crossing), t1)
        inside = np.where(vx == 0, ux0 > 0, b > a)
        return sigma * np.where(inside, np.where(vx == 0, t1 - t0, b - a), 0.0)
    a = np.sum(rate * rate, axis=-1)
    b = 2 * np.sum(start * rate, axis=-1)
    c = float(start @ start)
    if shape == "sphere":
        disc = b * b - 4 * a * (c - 1)
        root = np.sqrt(np.maximum(disc, 0.0))
        enter = np.maximum((-b - root) / (2 * a), t0)
        leave = np.minimum((-b + root) / (2 * a), t1)
        return sigma * np.where(disc > 0, np.maximum(leave - enter, 0.0), 0.0)
    if shape == "gaussian":
        # exp(-(a t^2 + b t + c) / (2 w^2)): complete the square and integrate with erf.
        w2 = 2 * volume.width**2
        m = -b / (2 * a)
        k = np.exp(-(c - b * b / (4 * a)) / w2)
        s = np.sqrt(a / w2)
        erf = _erf(s * (t1 - m)).astype(np.float64) - _erf(s * (t0 - m)).astype(np.float64)
        return sigma * k * math.sqrt(math.pi) / (2 * s) * erf
    raise NoClosedFormError(f"volume.shape = {shape!r}: no closed form")  # pragma: no cover


def reference_image(scene: Scene) -> npt.NDArray[np.float32]:
    """The exact RGBA image (H, W, 4) as the runner writes it (render.mode)."""
    tau = optical_depth(scene)
    transmittance = np.exp(-tau)
    opacity = -np.expm1(-tau)
    image = np.zeros((*tau.shape, 4))
    if scene.render.mode == "absorption":
        image[..., :3] = transmittance[..., None] * np.array(scene.render.background[:3])
    else:  # constant emission colour: the integral of T sigma c dt is c (1 - T)
        image[..., :3] = opacity[..., None] * np.array(scene.volume.color)
    image[..., 3] = opacity
    return image.astype(np.float32)


def write_reference(scene: Scene, path: Path, tolerance: float = 1e-3) -> str:
    """Write the reference EXR: closed form where there is one, else the converged fp64
    integration (the procedural volumes). Returns how it was made."""
    if scene.volume.kind in PROCEDURAL_KINDS:
        converged = procedural_reference(scene, tolerance, assets_dir=path.parent / "assets")
        image = converged.image.astype(np.float32)
        how = (
            f"fp64 integration, {converged.steps} steps, last doubling changed "
            f"{converged.change:.2e} (tolerance {tolerance:g})"
        )
    else:
        image = reference_image(scene)
        how = "closed form"
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.tmp")
    with OpenEXR.File(header, {"RGBA": image}) as exr:
        exr.write(str(temporary))
    temporary.replace(path)
    return how


# ---------------------------------------------------------------------------------------------
# The fp64 CPU integrator for the procedural fireball: the shader's volume function ported (the
# same Improved Noise with Perlin's table, the same time wrap, the LUT read as the GPU's linear
# filter reads it), integrated with the shader's per-segment formula, in fp64, with the step
# count doubled until the image stops changing by more than the tolerance.


def _turbulence(p: Array, frequency: float, offset: Array, octaves: int) -> Array:
    """The shader's procedural turbulence: sum of |noise| over octaves, offsets wrapped."""
    from .bake import improved_noise  # noqa: PLC0415 - bake imports this module's neighbours

    total = np.zeros(len(p))
    scale = 1.0
    for _ in range(octaves):
        q = p * frequency * scale + np.mod(offset * scale, 256.0)
        total += np.abs(improved_noise(q[:, 0], q[:, 1], q[:, 2])) / scale
        scale *= 2.0
    return total


def _lut(stops: Any, u: Array) -> Array:
    """A baked ramp read at u as the GPU's linear filter reads it (texel centres, clamped)."""
    from .lut import bake_gradient

    table = bake_gradient(stops)
    centres = (np.arange(len(table)) + 0.5) / len(table)
    return np.stack([np.interp(u, centres, table[:, k]) for k in range(4)], axis=1)


def _linear_filter(texture: Array, coordinates: Array, repeat: bool) -> Array:
    """Trilinear (3D, (D, H, W)) or bilinear (2D, (H, W, C)) filtering at normalised
    coordinates (N, 3) or (N, 2), x first, texel centres at (i + 0.5) / n, as the GPU samples."""
    axes = coordinates.shape[1]
    sizes = texture.shape[:axes][::-1]
    position = coordinates * np.array(sizes) - 0.5
    base = np.floor(position)
    fraction = position - base
    result = 0.0
    for corner in range(1 << axes):
        index, weight = [], np.ones(len(coordinates))
        for a in range(axes):
            bit = (corner >> a) & 1
            i = base[:, a].astype(np.int64) + bit
            i = np.mod(i, sizes[a]) if repeat else np.clip(i, 0, sizes[a] - 1)
            index.append(i)
            weight = weight * (fraction[:, a] if bit else 1 - fraction[:, a])
        value = texture[tuple(index[::-1])]  # arrays are stored slowest axis first
        result = result + (weight[:, None] * value if value.ndim == 2 else weight * value)
    return result


@dataclass
class _Assets:
    noise: Array | None = None  # (D, H, W) for the flame
    profile: Array | None = None  # (H, W, 4)


def _flame_assets(scene: Scene, assets_dir: Path | None) -> _Assets:
    from .bake import NOISE_SIZE, flame_assets  # noqa: PLC0415

    if assets_dir is None:
        raise NoClosedFormError("the flame's fp64 integration needs its baked assets folder")
    files = flame_assets(scene, assets_dir)
    noise = np.fromfile(files.noise, dtype=np.float32).astype(np.float64)
    with OpenEXR.File(str(files.profile)) as exr:
        channels = exr.channels()
        pixels = channels["RGBA"].pixels if "RGBA" in channels else channels["RGB"].pixels
    profile = np.asarray(pixels, dtype=np.float64)
    if profile.shape[2] == 3:
        profile = np.concatenate([profile, np.ones((*profile.shape[:2], 1))], axis=2)
    return _Assets(noise.reshape((NOISE_SIZE,) * 3), profile)


def _volume_samples(scene: Scene, points: Array, assets: _Assets) -> tuple[Array, Array]:
    """Extinction (N,) and emitted colour (N, 3) of the procedural volume at world points."""
    volume = scene.volume
    lo, hi = (np.array(c, dtype=np.float64) for c in volume.bounds)
    p = (points - (lo + hi) / 2) / ((hi - lo) / 2)
    # The runner wraps time * time_scale by the noise period (256) in fp64; noise is periodic.
    offset = np.mod(volume.time * np.array(volume.time_scale, dtype=np.float64), 256.0)
    if volume.kind == "fireball":
        turbulence = _turbulence(p, volume.noise_freq, offset, volume.octaves)
        distance = np.linalg.norm(p, axis=1) + turbulence * volume.noise_amp
        rgba = _lut(volume.gradient, distance * volume.distance_scale)
        return volume.density * rgba[:, 3], rgba[:, :3]
    if volume.kind == "explosion":
        r0, r1, expansion, thickness, cooling, fade_time, t, _ = volume.params
        radius = r1 + (r0 - r1) * math.exp(-t / expansion)
        turbulence = _turbulence(p, volume.noise_freq, offset, volume.octaves)
        d = np.linalg.norm(p, axis=1) - radius + turbulence * volume.noise_amp
        occupancy = np.clip(-d / thickness, 0.0, 1.0)
        temperature = occupancy * math.exp(-t / cooling)
        rgba = _lut(volume.gradient, 1.0 - temperature)
        fade = math.exp(-t / fade_time)
        return volume.density * occupancy * fade * rgba[:, 3], rgba[:, :3]
    if volume.kind == "flame":
        assert assets.noise is not None and assets.profile is not None
        q = p * volume.noise_freq + offset
        turbulence = np.zeros(len(p))
        scale = 1.0
        for _ in range(volume.octaves):
            turbulence += np.abs(_linear_filter(assets.noise, q * scale, repeat=True)) / scale
            scale *= 2.0
        height = 0.5 * (p[:, 1] + 1.0) + turbulence * volume.noise_strength
        uv = np.stack([np.hypot(p[:, 0], p[:, 2]), 1.0 - height], axis=1)
        rgba = _linear_filter(assets.profile, uv, repeat=False)
        return volume.density * rgba[:, 3], rgba[:, :3]
    raise NoClosedFormError(  # pragma: no cover - procedural_reference checks the kind
        f"volume.kind = {volume.kind!r}: not ported to the fp64 integrator"
    )


def _march_fp64(scene: Scene, steps: int, assets: _Assets | None = None) -> Array:
    volume = scene.volume
    lo, hi = (np.array(c, dtype=np.float64) for c in volume.bounds)
    eye, d = camera_rays(scene)
    t0, t1 = box_interval(eye, d, lo, hi)
    span = np.where(t1 > t0, t1 - t0, 0.0).reshape(-1)
    dirs = d.reshape(-1, 3)
    t_start = t0.reshape(-1)
    radiance = np.zeros((len(span), 3))
    depth = np.zeros(len(span))
    dt = span / steps
    hit = span > 0
    for k in range(steps):
        t = t_start[hit] + (k + 0.5) * dt[hit]
        sigma, colour = _volume_samples(scene, eye + t[:, None] * dirs[hit], assets or _Assets())
        segment = sigma * dt[hit]
        transmittance = np.exp(-depth[hit])
        radiance[hit] += (transmittance * -np.expm1(-segment))[:, None] * colour
        depth[hit] += segment
    height, width = t0.shape
    image = np.zeros((height * width, 4))
    if scene.render.mode == "absorption":
        image[:, :3] = np.exp(-depth)[:, None] * np.array(scene.render.background[:3])
    else:
        image[:, :3] = radiance
    image[:, 3] = -np.expm1(-depth)
    return image.reshape(height, width, 4)


@dataclass
class Converged:
    image: Array
    steps: int
    change: float  # max abs change of the last doubling: the stated tolerance was met


PROCEDURAL_KINDS = ("fireball", "explosion", "flame")


def procedural_reference(
    scene: Scene,
    tolerance: float = 1e-3,
    start: int = 64,
    max_steps: int = 4096,
    assets_dir: Path | None = None,
) -> Converged:
    """A procedural volume's image in fp64, doubling the steps from `start` until no channel of
    any pixel changes by more than `tolerance` (the midpoint rule converges as h^2, so the last
    image is then within about tolerance / 3 of the limit). The flame reads its baked profile and
    noise, made in `assets_dir` as a render makes them."""
    if scene.volume.kind not in PROCEDURAL_KINDS:
        raise NoClosedFormError(
            f"volume.kind = {scene.volume.kind!r}: the fp64 integrator ports "
            + ", ".join(PROCEDURAL_KINDS)
        )
    assets = _flame_assets(scene, assets_dir) if scene.volume.kind == "flame" else _Assets()
    steps = start
    previous = _march_fp64(scene, steps, assets)
    while True:
        steps *= 2
        current = _march_fp64(scene, steps, assets)
        change = float(np.max(np.abs(current - previous)))
        if change <= tolerance or steps >= max_steps:
            return Converged(current, steps, change)
        previous = current
