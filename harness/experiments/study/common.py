"""What every finding of :mod:`harness.experiments.study.paper_findings` shares: the three verdicts, reading one run's
status and metrics, and pooling per-run verdicts into one."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from harness.experiments.sweep.sweepdir import FinishedRun
from harness.experiments.sweep.sweepdir import run_metric as metric
from harness.experiments.sweep.sweepdir import run_status as status  # noqa: F401 - the study's name for it
from harness.run.contract import SYSTEM_OUTCOMES
from harness.stats.verdict import Verdict

# the study's names for the members of the one verdict enumeration
AGREES = Verdict.AGREES
DIFFERS = Verdict.DIFFERS
CANNOT_TELL = Verdict.CANNOT_TELL
NO_CLAIM = Verdict.NOT_APPLICABLE
#: A claim the data cannot contradict (a rule of :mod:`harness.experiments.study.testable` says why).
NOT_TESTABLE = Verdict.NOT_TESTABLE
#: A row that ran no test (too few values, nothing to compare): never read as "not significant".
NO_TEST = Verdict.NO_TEST
#: Statuses that are outcomes of the system (the others are infrastructure failures).
OUTCOMES = SYSTEM_OUTCOMES


@dataclass(frozen=True)
class ClaimVerdict:
    """A claim's :class:`~harness.stats.verdict.Verdict` (:data:`AGREES`, :data:`DIFFERS`, :data:`CANNOT_TELL`,
    :data:`NOT_TESTABLE`, :data:`NO_TEST` or :data:`NO_CLAIM`; :data:`CANNOT_TELL` may carry its scene count, as
    "cannot tell (3 scenes)"), and why."""

    verdict: str
    why: str

    def text(self) -> str:
        return f"{self.verdict}: {self.why}" if self.why else self.verdict


def no_test(reason: str) -> ClaimVerdict:
    """The verdict of a row that ran no test: reads "no test: REASON"."""
    return ClaimVerdict(NO_TEST, reason)


def not_testable(reason: str) -> ClaimVerdict:
    """The verdict of a claim the data cannot contradict: reads "not testable here: REASON"."""
    return ClaimVerdict(NOT_TESTABLE, reason)


def interval(value: object) -> tuple[float, float] | None:
    if isinstance(value, (list, tuple)) and len(value) == 2 and all(isinstance(v, (int, float)) for v in value):
        return float(value[0]), float(value[1])
    return None


def majority(verdicts: Sequence[str], what: str) -> ClaimVerdict:
    """The verdict more than half of ``verdicts`` (one per run) share; cannot tell without one (``what``: the runs,
    e.g. "runs with a ratio")."""
    if not verdicts:
        return ClaimVerdict(CANNOT_TELL, f"no {what}")
    counts = {v: verdicts.count(v) for v in (AGREES, DIFFERS, CANNOT_TELL)}
    tally = (f"{counts[AGREES]} agree, {counts[DIFFERS]} differ, {counts[CANNOT_TELL]} cannot tell of "
             f"{len(verdicts)} {what}")
    for v in (AGREES, DIFFERS):
        if 2 * counts[v] > len(verdicts):
            return ClaimVerdict(v, tally)
    return ClaimVerdict(CANNOT_TELL, f"no majority: {tally}")


def dataset_name(dataset: str) -> str:
    """A dataset's name: a catalog name as is, a path's last part."""
    return Path(dataset).name


def initialised(run: FinishedRun) -> bool:
    """The system produced at least one tracked pose."""
    n = metric(run, "n_tracked")
    return math.isfinite(n) and n > 0
