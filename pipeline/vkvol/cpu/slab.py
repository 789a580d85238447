"""The ray / axis-aligned box slab test in fp64, the exact answer `vkvol_intersect_box`
(shaders/include/ray_box.glsl) approximates in fp32 (Kay and Kajiya's slabs)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

# The shader treats |d| < 1e-30 as parallel, so a hit further away than 1e30 is by definition
# not a hit (docs/architecture.md); `intersect_box(..., t_limit=T_LIMIT)` models that.
T_LIMIT = 1e30


def intersect_box(
    origin: npt.ArrayLike,
    direction: npt.ArrayLike,
    box_min: npt.ArrayLike,
    box_max: npt.ArrayLike,
    t_limit: float = np.inf,
) -> tuple[npt.NDArray[np.bool_], Array, Array]:
    """Whether each ray origin + t * direction, 0 <= t <= t_limit, meets the closed box, and the
    segment [t_near, t_far] it has inside (t_near clamped to 0 when the origin is inside). The
    last axis holds x, y, z; the others broadcast. A component of exactly 0 is parallel to its
    slab; a ray with a non-finite component misses."""
    o = np.asarray(origin, dtype=np.float64)
    d = np.asarray(direction, dtype=np.float64)
    lo = np.asarray(box_min, dtype=np.float64)
    hi = np.asarray(box_max, dtype=np.float64)
    finite = np.all(np.isfinite(o), axis=-1) & np.all(np.isfinite(d), axis=-1)
    o = np.where(finite[..., None], o, 0.0)
    d = np.where(finite[..., None], d, 1.0)
    parallel = d == 0.0
    inside = (o >= lo) & (o <= hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - o) / np.where(parallel, 1.0, d)
        t1 = (hi - o) / np.where(parallel, 1.0, d)
    enter = np.where(parallel, -np.inf, np.minimum(t0, t1))
    leave = np.where(parallel, np.inf, np.maximum(t0, t1))
    t_near = np.maximum(enter.max(axis=-1), 0.0)
    t_far = np.minimum(leave.min(axis=-1), t_limit)
    hit = finite & np.all(inside | ~parallel, axis=-1) & (t_near <= t_far)
    return hit, t_near, t_far
