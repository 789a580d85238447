"""`vkvol.runner.run_render` when the runner breaks its output protocol. This is the one case the
real runner cannot produce on purpose, so a stand-in script plays a runner that exits 0 without
a `done` event: vkvol must call that an error, quoting what the runner printed, rather than
read a manifest that was never announced."""

from __future__ import annotations

import stat
import sys
from pathlib import Path

import pytest
from vkvol.runner import RunnerError, run_render

STAND_IN = """\
import sys
print("not json at all", flush=True)
sys.exit(0)
"""


def test_a_runner_that_exits_0_without_a_done_event_is_an_error(tmp_path: Path) -> None:
    """The stand-in prints one line that is no event and exits 0, as a broken runner could."""
    path = tmp_path / "stand-in-runner"
    path.write_text(f"#!{sys.executable}\n{STAND_IN}")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    job = tmp_path / "job.json"
    job.write_text('{"version": 2, "images": []}')
    with pytest.raises(RunnerError, match="without a 'done' event.*not json at all") as caught:
        run_render(job, tmp_path / "out", runner=path)
    assert caught.value.exit_code == 1
