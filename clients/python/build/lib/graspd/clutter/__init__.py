"""The paper's clutter-removal protocol as a client of the three services.

- protocol.py: the rules (what a round is, when it ends, how failures are counted) and the
  configuration;
- runner.py: the runner that plays rounds against the services;
- records.py: a run's folder, its records and its manifest (and when a run may resume);
- summary.py and stats.py: the results table, its intervals and paired comparisons.
"""

from graspd.clutter.protocol import (
    CAUSES,
    ClutterConfig,
    SameFailureRule,
    failure_cause,
    first_untried,
    position_approach,
)
from graspd.clutter.records import RunMismatchError, read_results
from graspd.clutter.runner import ClutterRunner, RoundInterrupted
from graspd.clutter.summary import summarize, summary_png

__all__ = [
    "CAUSES",
    "ClutterConfig",
    "ClutterRunner",
    "RoundInterrupted",
    "RunMismatchError",
    "SameFailureRule",
    "failure_cause",
    "first_untried",
    "position_approach",
    "read_results",
    "summarize",
    "summary_png",
]
