"""The default colour ramps of the procedural volumes: stops [pos, r, g, b, a] in linear RGB."""

from __future__ import annotations

__all__ = ["DEFAULT_EXPLOSION_GRADIENT", "DEFAULT_FIRE_GRADIENT", "DEFAULT_FLAME_GRADIENT"]

# White-yellow core (HDR, rgb > 1), orange, red, dark smoke, then fully transparent from 0.95 on,
# so that the look-up, which clamps at the end of the ramp, leaks nothing outside the flame.
# Stops are [pos, r, g, b, a] in linear RGB; alpha is scaled by `density` in the shader.
DEFAULT_FIRE_GRADIENT: list[list[float]] = [
    [0.00, 6.00, 5.00, 3.00, 1.00],
    [0.25, 4.00, 2.20, 0.60, 0.90],
    [0.45, 2.00, 0.60, 0.08, 0.60],
    [0.65, 0.60, 0.10, 0.02, 0.35],
    [0.82, 0.05, 0.04, 0.04, 0.15],
    [0.95, 0.02, 0.02, 0.02, 0.00],
    [1.00, 0.02, 0.02, 0.02, 0.00],
]

# The flame's default profile is baked through this ramp, indexed by 1 - temperature: a white-
# yellow core (HDR), yellow, orange, a thin deep-red rim, and nothing at the flame's edge. A
# candle flame is thin, so its opacities are low; the profile's alpha is scaled by `density`.
DEFAULT_FLAME_GRADIENT: list[list[float]] = [
    [0.00, 9.00, 7.50, 4.50, 0.60],
    [0.25, 6.00, 3.60, 1.00, 0.50],
    [0.50, 3.20, 1.10, 0.18, 0.35],
    [0.75, 1.20, 0.22, 0.04, 0.18],
    [0.90, 0.40, 0.05, 0.02, 0.06],
    [1.00, 0.10, 0.01, 0.01, 0.00],
]

# The explosion's ramp, indexed by 1 - temperature: white-hot core (HDR), orange, deep red, then
# smoke, dark grey and grey. Unlike the fireball's, the alpha stays high at the cold end: cold
# smoke is opaque (the shader fades all of it with time instead).
DEFAULT_EXPLOSION_GRADIENT: list[list[float]] = [
    [0.00, 8.00, 6.50, 4.00, 0.90],
    [0.25, 4.50, 1.60, 0.30, 0.85],
    [0.50, 1.10, 0.14, 0.03, 0.80],
    [0.70, 0.07, 0.06, 0.055, 0.70],
    [1.00, 0.30, 0.29, 0.28, 0.60],
]
