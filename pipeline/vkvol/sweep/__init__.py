"""`vkvol sweep`: a parameter sweep of a scene rendered in one runner process, each point timed
and scored against its reference, with a report of speed against error (docs/sweep.md).

- `params`, `expand`: swept keys and the points they make (at most `MAX_SWEEP_POINTS`, counted
  before any is made); `pareto`: the front and the budget
- `config`: the sweep's settings; `plan`: each point's job and content key (`keys`)
- `merge`: one job for the whole sweep; `records`: what each rendered point left
- `references`: what the points are scored against; `run`: the sweep; `manifest`: its manifest
"""

from .config import SweepConfig, config_from
from .expand import MAX_SWEEP_POINTS, SweepPoint, expand, sweep_size
from .merge import merge_jobs
from .params import Param, ValueRange, parse_param
from .pareto import cheapest_within, pareto_front
from .references import reference_scene
from .run import SweepBusy, SweepFailed, SweepInterrupted, SweepOutcome, run_sweep

__all__ = [
    "MAX_SWEEP_POINTS",
    "Param",
    "SweepBusy",
    "SweepConfig",
    "SweepFailed",
    "SweepInterrupted",
    "SweepOutcome",
    "SweepPoint",
    "ValueRange",
    "cheapest_within",
    "config_from",
    "expand",
    "merge_jobs",
    "pareto_front",
    "parse_param",
    "reference_scene",
    "run_sweep",
    "sweep_size",
]
