"""The service's job store on real databases, SQLite in WAL mode and PostgreSQL (Alembic's
migrations bringing each to the models' schema): every change of state is one of
the listed transitions, an Idempotency-Key returns the same job, claims never give one task to
two workers (8 threads over 60 tasks), an expired lease goes back to the queue with the next
attempt and fences the late writer, cancel sticks, and a failed job can be retried."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import Engine, text
from sqlalchemy.orm import Session
from support.paths import REPO_ROOT
from vkvol_service.db import JobRow, TaskRow, open_database
from vkvol_service.states import (
    JOB_STATES,
    JOB_TRANSITIONS,
    TASK_STATES,
    TASK_TRANSITIONS,
    IllegalTransition,
    check,
    transition_table,
)
from vkvol_service.store import (
    MAX_ATTEMPTS,
    IdempotencyConflict,
    RetryWhileRunning,
    cancel,
    claim,
    finish,
    heartbeat,
    mark_dispatched,
    queued_tasks,
    requeue_expired,
    retry,
    submit,
)

LEASE = 30.0


@pytest.fixture(params=["sqlite", "postgresql"])
def engine(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Engine]:
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path / 'service.db'}"
    else:
        url = request.getfixturevalue("postgres").database()
    engine = open_database(url)
    yield engine
    engine.dispose()


def job_state(engine: Engine, job_id: str) -> str:
    with Session(engine) as session:
        return session.get_one(JobRow, job_id).state


def task_states(engine: Engine, job_id: str) -> list[str]:
    with Session(engine) as session:
        return [t.state for t in session.get_one(JobRow, job_id).tasks]


def test_the_tables_name_every_state_and_refuse_the_rest() -> None:
    assert set(JOB_TRANSITIONS) == set(JOB_STATES)
    assert set(TASK_TRANSITIONS) == set(TASK_STATES)
    for table, states in ((JOB_TRANSITIONS, JOB_STATES), (TASK_TRANSITIONS, TASK_STATES)):
        assert all(set(targets) <= set(states) for targets in table.values())
    check("job", "queued", "active")
    with pytest.raises(IllegalTransition, match="cannot go from completed to queued"):
        check("job", "completed", "queued")
    with pytest.raises(IllegalTransition, match=r"from queued: active, canceled"):
        check("task", "queued", "completed")


@pytest.mark.parametrize("engine", ["sqlite"], indirect=True)
def test_sqlite_is_in_wal_mode(engine: Engine) -> None:
    with engine.connect() as connection:
        assert connection.execute(text("PRAGMA journal_mode")).scalar() == "wal"


def test_an_idempotency_key_returns_the_same_job(engine: Engine) -> None:
    first, made = submit(engine, {"scene": "a"}, [{"i": 0}], idempotency_key="build-17")
    again, made_again = submit(engine, {"scene": "a"}, [{"i": 0}], idempotency_key="build-17")
    assert (made, made_again) == (True, False) and again == first
    with pytest.raises(IdempotencyConflict, match="'build-17' was used for another submission"):
        submit(engine, {"scene": "b"}, [{"i": 0}], idempotency_key="build-17")
    other, _ = submit(engine, {"scene": "a"}, [{"i": 0}])
    assert other != first


def test_claims_follow_priority_then_age_and_settle_the_job(engine: Engine) -> None:
    low, _ = submit(engine, {}, [{"i": 0}, {"i": 1}], now=1.0)
    high, _ = submit(engine, {}, [{"i": 0}], priority=5, now=2.0)
    order = [claim(engine, "w", LEASE, now=3.0) for _ in range(4)]
    assert [(c.job_id, c.index) for c in order if c] == [(high, 0), (low, 0), (low, 1)]
    assert order[3] is None
    assert job_state(engine, low) == "active"
    first = order[1]
    assert first is not None and first.attempt == 1
    assert finish(engine, first.task_id, 1, "completed", result={"exr": "a"}, now=4.0)
    assert job_state(engine, low) == "active"
    second = order[2]
    assert second is not None and finish(engine, second.task_id, 1, "completed", now=5.0)
    assert job_state(engine, low) == "completed"


def test_no_task_is_claimed_twice_by_concurrent_workers(engine: Engine) -> None:
    jobs = [submit(engine, {}, [{"i": i} for i in range(6)])[0] for _ in range(10)]
    claimed: list[tuple[str, int]] = []
    lock = threading.Lock()

    def work(name: str) -> None:
        while (task := claim(engine, name, LEASE)) is not None:
            assert finish(engine, task.task_id, task.attempt, "completed")
            with lock:
                claimed.append((task.job_id, task.index))

    threads = [threading.Thread(target=work, args=(f"w{i}",)) for i in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert sorted(claimed) == sorted((j, i) for j in jobs for i in range(6))
    assert all(job_state(engine, j) == "completed" for j in jobs)


def test_an_expired_lease_is_requeued_and_fences_the_late_writer(engine: Engine) -> None:
    job, _ = submit(engine, {}, [{"i": 0}])
    lost = claim(engine, "w1", LEASE, now=100.0)
    assert lost is not None and lost.attempt == 1
    assert heartbeat(engine, lost.task_id, 1, LEASE, progress=0.5, now=120.0) == "ok"
    assert requeue_expired(engine, now=140.0) == []  # the heartbeat extended it to 150
    assert requeue_expired(engine, now=151.0) == [lost.task_id]
    assert job_state(engine, job) == "queued"  # nothing of it runs or is done
    taken = claim(engine, "w2", LEASE, now=152.0)
    assert taken is not None and taken.attempt == 2 and taken.task_id == lost.task_id
    # The first worker comes back: its heartbeat and its result are refused.
    assert heartbeat(engine, lost.task_id, 1, LEASE, now=153.0) == "lost"
    assert not finish(engine, lost.task_id, 1, "completed", result={"exr": "late"}, now=153.0)
    assert finish(engine, taken.task_id, 2, "completed", result={"exr": "b"}, now=160.0)
    with Session(engine) as session:
        task = session.get_one(TaskRow, taken.task_id)
        assert (task.state, task.attempt, task.result) == ("completed", 2, {"exr": "b"})
    assert job_state(engine, job) == "completed"


def test_a_canceled_job_stays_canceled(engine: Engine) -> None:
    job, _ = submit(engine, {}, [{"i": 0}, {"i": 1}, {"i": 2}])
    running = claim(engine, "w", LEASE)
    assert running is not None
    assert cancel(engine, job) == "cancel-requested"
    assert task_states(engine, job) == ["active", "canceled", "canceled"]
    assert claim(engine, "w", LEASE) is None  # nothing of it is handed out
    assert heartbeat(engine, running.task_id, running.attempt, LEASE) == "cancel"
    # The runner finished anyway: its result is dropped, the task is canceled.
    assert finish(engine, running.task_id, running.attempt, "completed", result={"exr": "x"})
    with Session(engine) as session:
        task = session.get_one(TaskRow, running.task_id)
        assert (task.state, task.result) == ("canceled", None)
    assert job_state(engine, job) == "canceled"
    assert cancel(engine, job) == "canceled"
    queued, _ = submit(engine, {}, [{"i": 0}])
    assert cancel(engine, queued) == "canceled"  # before anything ran


def test_a_failed_job_fails_fast_and_can_be_retried(engine: Engine) -> None:
    job, _ = submit(engine, {}, [{"i": 0}, {"i": 1}, {"i": 2}])
    done = claim(engine, "w", LEASE)
    bad = claim(engine, "w", LEASE)
    assert done is not None and bad is not None
    assert finish(engine, done.task_id, 1, "completed", result={"exr": "a"})
    assert finish(engine, bad.task_id, 1, "failed", error="scene.toml: render.steps: too big")
    assert job_state(engine, job) == "failed"
    assert task_states(engine, job) == ["completed", "failed", "canceled"]
    with Session(engine) as session:
        assert session.get_one(JobRow, job).error == "task 1: scene.toml: render.steps: too big"
    with pytest.raises(IllegalTransition):
        retry(engine, submit(engine, {}, [{"i": 0}])[0])  # a queued job is not retried
    assert retry(engine, job) == "queued"
    assert task_states(engine, job) == ["completed", "queued", "queued"]
    again = claim(engine, "w", LEASE)
    assert again is not None and again.index == 1 and again.attempt == 2


def test_the_service_page_holds_the_generated_tables() -> None:
    page = (REPO_ROOT / "docs" / "service.md").read_text(encoding="utf-8")
    for kind in ("job", "task"):
        begin, end = f"<!-- {kind}-transitions -->\n", f"\n<!-- /{kind}-transitions -->"
        assert page.split(begin)[1].split(end)[0] == transition_table(kind)  # type: ignore[arg-type]


def test_a_retried_fault_waits_out_its_backoff(engine: Engine) -> None:
    job, _ = submit(engine, {}, [{"i": 0}, {"i": 1}])
    first = claim(engine, "w", LEASE, now=10.0)
    assert first is not None and first.index == 0
    assert finish(engine, first.task_id, 1, "queued", error="crash", fault="crash",
                  backoff_s=4.0, now=11.0)  # fmt: skip
    second = claim(engine, "w", LEASE, now=12.0)
    assert second is not None and second.index == 1  # the first waits until 15
    assert claim(engine, "w", LEASE, now=14.0) is None
    again = claim(engine, "w", LEASE, now=15.0)
    assert again is not None and again.task_id == first.task_id and again.attempt == 2


def test_a_task_is_claimed_by_its_id_once(engine: Engine) -> None:
    """The Redis mode's claim: by the id a message carries; a second delivery claims nothing."""
    job, _ = submit(engine, {}, [{"i": 0}, {"i": 1}])
    ids = queued_tasks(engine, job_id=job)
    assert len(ids) == 2
    taken = claim(engine, "w1", LEASE, task_id=ids[1])
    assert taken is not None and taken.index == 1
    assert claim(engine, "w2", LEASE, task_id=ids[1]) is None
    assert queued_tasks(engine) == ids[:1]


def test_tasks_whose_message_is_old_are_found_to_announce_again(engine: Engine) -> None:
    job, _ = submit(engine, {}, [{"i": 0}, {"i": 1}, {"i": 2}])
    ids = queued_tasks(engine, job_id=job)
    mark_dispatched(engine, ids[:2], now=100.0)
    mark_dispatched(engine, ids[1:2], now=200.0)
    # Never announced, or announced before 150: the first and the third.
    assert queued_tasks(engine, dispatched_before=150.0) == [ids[0], ids[2]]


def test_the_migrations_make_the_models_schema(engine: Engine) -> None:
    """Alembic's revisions and the SQLAlchemy models define one schema: no difference left."""
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext
    from vkvol_service.db import Base

    with engine.connect() as connection:
        context = MigrationContext.configure(connection)
        assert compare_metadata(context, Base.metadata) == []
        assert context.get_current_revision() is not None


def test_a_lease_lost_on_the_last_try_fails_the_task(engine: Engine) -> None:
    job, _ = submit(engine, {}, [{"i": 0}])
    for attempt in range(1, MAX_ATTEMPTS + 1):
        taken = claim(engine, "w", LEASE, now=100.0 * attempt)
        assert taken is not None and taken.attempt == attempt and taken.tries == attempt
        requeue_expired(engine, now=100.0 * attempt + LEASE + 1)
    assert job_state(engine, job) == "failed"
    assert task_states(engine, job) == ["failed"]


def test_a_task_of_a_failed_job_neither_runs_again_nor_is_announced(engine: Engine) -> None:
    job, _ = submit(engine, {}, [{"i": 0}, {"i": 1}])
    first, second = claim(engine, "w1", LEASE), claim(engine, "w2", LEASE)
    assert first is not None and second is not None
    assert finish(engine, first.task_id, 1, "failed", error="bad shader", fault="runner")
    assert job_state(engine, job) == "failed"
    # The other one crashed meanwhile: a fault that would be retried, in a job that failed.
    assert finish(engine, second.task_id, 1, "queued", error="crash", fault="crash")
    assert task_states(engine, job) == ["failed", "canceled"]
    assert queued_tasks(engine) == []


def test_a_retry_waits_for_running_tasks_and_counts_tries_afresh(engine: Engine) -> None:
    job, _ = submit(engine, {}, [{"i": 0}, {"i": 1}])
    first, second = claim(engine, "w1", LEASE), claim(engine, "w2", LEASE)
    assert first is not None and second is not None
    assert finish(engine, first.task_id, 1, "failed", error="bad", fault="runner")
    with pytest.raises(RetryWhileRunning, match="still has running tasks"):
        retry(engine, job)
    assert finish(engine, second.task_id, 1, "completed")  # dropped: its job failed
    assert retry(engine, job) == "queued"
    again = claim(engine, "w1", LEASE)
    assert again is not None and again.attempt == 2 and again.tries == 1


def test_cancels_racing_the_last_finish_are_never_lost(engine: Engine) -> None:
    """A cancel and the last task's finish at the same moment, 40 times: each job ends
    completed with its task completed, or canceled with its task canceled; none is left
    cancel-requested with nothing running."""
    jobs = [submit(engine, {}, [{"i": 0}])[0] for _ in range(40)]
    claims = [claim(engine, "w", LEASE) for _ in jobs]
    start = threading.Barrier(8)

    def finisher(part: int) -> None:
        start.wait()
        for taken in claims[part::4]:
            assert taken is not None
            finish(engine, taken.task_id, 1, "completed", result={"exr": "x"})

    def canceler(part: int) -> None:
        start.wait()
        for job in jobs[part::4]:
            cancel(engine, job)

    threads = [threading.Thread(target=work, args=(part,))
               for part in range(4) for work in (finisher, canceler)]  # fmt: skip
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for job in jobs:
        state, tasks = job_state(engine, job), task_states(engine, job)
        assert (state, tasks) in (("completed", ["completed"]), ("canceled", ["canceled"]))
