"""The states of a job and of its tasks, and the only transitions between them (after
Flamenco's job and task states). Every change of state in the store goes through `check`, so a
transition that is not listed here cannot happen, and docs/service.md's tables are generated
from these.

A job is a scene and an optional sweep; its tasks are the renders it splits into. A job is
`active` once any of its tasks is claimed; `cancel-requested` while tasks that were running when
it was canceled stop; `completed` when every task is; `failed` when a task fails for good (a
compile error, a bad scene, retries spent); a failed or canceled job can be queued again."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

__all__ = [
    "ENDED",
    "JOB_STATES",
    "JOB_TRANSITIONS",
    "TASK_STATES",
    "TASK_TRANSITIONS",
    "IllegalTransition",
    "JobState",
    "TaskState",
    "check",
    "transition_table",
]

JobState = Literal["queued", "active", "cancel-requested", "canceled", "completed", "failed"]
TaskState = Literal["queued", "active", "canceled", "completed", "failed"]

JOB_STATES: tuple[JobState, ...] = (
    "queued", "active", "cancel-requested", "canceled", "completed", "failed",
)  # fmt: skip
TASK_STATES: tuple[TaskState, ...] = ("queued", "active", "canceled", "completed", "failed")
# The states in which a job or a task is not running and will not run unless retried.
ENDED = ("completed", "failed", "canceled")

# From each state, the states it may go to, and why.
JOB_TRANSITIONS: Mapping[str, Mapping[str, str]] = {
    "queued": {
        "active": "a worker claimed one of its tasks",
        "canceled": "canceled before any task ran",
    },
    "active": {
        "completed": "its last task completed",
        "failed": "a task failed for good (bad input, or its retries spent)",
        "cancel-requested": "canceled while tasks run: they are stopped",
        "queued": "every running task's lease expired and went back to the queue",
    },
    "cancel-requested": {"canceled": "its last running task stopped"},
    "canceled": {"queued": "retried: its unfinished tasks are queued again"},
    "failed": {"queued": "retried: its failed and unfinished tasks are queued again"},
    "completed": {},
}
TASK_TRANSITIONS: Mapping[str, Mapping[str, str]] = {
    "queued": {
        "active": "a worker claimed it, with a lease and the next attempt number",
        "canceled": "its job was canceled",
    },
    "active": {
        "completed": "its worker finished it, within its lease and attempt",
        "failed": "its worker reported a failure that a retry cannot mend",
        "queued": "its lease expired, or an infrastructure fault asks for a retry",
        "canceled": "its job was canceled and its runner stopped",
    },
    "canceled": {"queued": "its job was retried"},
    "failed": {"queued": "its job was retried"},
    "completed": {},
}


class IllegalTransition(ValueError):
    """A change of state that the tables do not allow."""


def check(kind: Literal["job", "task"], old: str, new: str) -> None:
    """Raise IllegalTransition unless `old` -> `new` is a listed transition of a `kind`."""
    table = JOB_TRANSITIONS if kind == "job" else TASK_TRANSITIONS
    if old not in table:
        raise IllegalTransition(f"{kind} state {old!r} is not a state")
    if new not in table[old]:
        allowed = ", ".join(table[old]) or "none: it is final"
        raise IllegalTransition(f"a {kind} cannot go from {old} to {new} (from {old}: {allowed})")


def transition_table(kind: Literal["job", "task"]) -> str:
    """The transitions of a `kind` as a Markdown table (docs/service.md)."""
    table = JOB_TRANSITIONS if kind == "job" else TASK_TRANSITIONS
    rows = ["| from | to | when |", "| --- | --- | --- |"]
    for old, targets in table.items():
        if not targets:
            rows.append(f"| `{old}` | | final |")
        for new, why in targets.items():
            rows.append(f"| `{old}` | `{new}` | {why} |")
    return "\n".join(rows)
