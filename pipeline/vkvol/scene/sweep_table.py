"""The scene's optional `[sweep]` table: the defaults of `vkvol sweep`."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, field_validator
from pydantic_core import PydanticCustomError

from .fields import LIMITS, Table

__all__ = ["SWEEP_METRICS", "SWEEP_REFERENCES", "Sweep"]


SWEEP_METRICS: tuple[str, ...] = ("flip", "rmse", "max_abs")
SWEEP_REFERENCES: tuple[str, ...] = ("auto", "closed-form", "fp64", "converged")


class Sweep(Table):
    """`vkvol sweep`'s defaults (docs/sweep.md); `vkvol render` ignores the table."""

    # Swept key -> its values, or "START:STOP:COUNT"; --param replaces the whole table.
    params: dict[str, list[Any] | str] = Field(default_factory=dict)
    zip: bool = False  # pair the values instead of the grid product
    repeat: Annotated[int, Field(ge=1, le=100)] = 3  # timed renders per point (their median)
    warm_up: bool = True  # one untimed render per point first
    # The error budget of the recommendation: one metric and its bound.
    budget: dict[Literal["flip", "rmse", "max_abs"], Annotated[float, Field(gt=0.0)]] = Field(
        default_factory=lambda: {"flip": 0.01}
    )
    # What the points are scored against: "closed-form" (homogeneous box, analytic media), "fp64"
    # (the CPU integrator), "converged" (a compute render at reference_steps, checked against
    # twice as many), or "auto": the first of these the scene has.
    reference: Literal["auto", "closed-form", "fp64", "converged"] = "auto"
    reference_steps: Annotated[int, Field(ge=1, le=LIMITS.limit("steps"))] = 1024
    reference_tolerance: Annotated[float, Field(gt=0.0)] = 1e-3
    # The shadow rays of every reference when any point has shadow rays.
    reference_shadow_steps: Annotated[int, Field(ge=1, le=LIMITS.limit("shadow_steps"))] = 64

    @field_validator("budget")
    @classmethod
    def _one_budget(cls, value: dict[str, float]) -> dict[str, float]:
        if len(value) != 1:
            raise PydanticCustomError("one_budget", "must have exactly one of flip, rmse, max_abs")
        return value
