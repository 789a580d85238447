"""The speed/error front and the budget (`vkvol.sweep.pareto`) on a fixture of known points."""

from __future__ import annotations

from support.paths import SCENES
from vkvol.sweep import (
    cheapest_within,
    pareto_front,
)

FIREBALL = SCENES / "fireball.toml"


def test_pareto_front_on_a_fixture() -> None:
    points = [
        {"gpu_ms": 10, "flip": 0.20},  # 0: fastest
        {"gpu_ms": 20, "flip": 0.10},  # 1: front
        {"gpu_ms": 25, "flip": 0.15},  # 2: beaten by 1
        {"gpu_ms": 40, "flip": 0.01},  # 3: front
        {"gpu_ms": 50, "flip": 0.01},  # 4: as good as 3, slower
        {"gpu_ms": 80, "flip": 0.005},  # 5: the most accurate
    ]
    assert pareto_front(points) == [0, 1, 3, 5]
    assert cheapest_within(points, 0.01) == 3
    assert cheapest_within(points, 0.5) == 0
    assert cheapest_within(points, 0.001) is None
