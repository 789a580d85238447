"""The Pareto front of time against error, and the cheapest point within an error budget."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

__all__ = ["cheapest_within", "pareto_front"]


def pareto_front(
    points: Sequence[Mapping[str, float]], time: str = "gpu_ms", error: str = "flip"
) -> list[int]:
    """Indices of the points no other point beats on both time and error (ties keep both),
    sorted by time."""
    order = sorted(range(len(points)), key=lambda i: (points[i][time], points[i][error]))
    front, best_error = [], float("inf")
    for i in order:
        if points[i][error] < best_error or (
            front and points[i][error] == best_error and points[i][time] == points[front[-1]][time]
        ):
            front.append(i)
            best_error = min(best_error, points[i][error])
    return front


def cheapest_within(
    points: Sequence[Mapping[str, float]], budget: float, time: str = "gpu_ms", error: str = "flip"
) -> int | None:
    """The fastest point whose error is within the budget, or None."""
    ok = [i for i, p in enumerate(points) if p[error] <= budget]
    return min(ok, key=lambda i: (points[i][time], points[i][error])) if ok else None
