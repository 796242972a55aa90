"""What a study cost and how far its repeats agreed: the sweep's wall time from its sessions (``sessions.jsonl``),
the runs' CPU time per system, and per arm x dataset whether every repeat ended the same way (status, tracked and
correct fractions), which tells how much run-to-run variation the repeats had left to sample."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harness.experiments.document import Section, fmt
from harness.experiments.sweep.sweepdir import FinishedRun, SweepSession, run_metric, run_status

#: Fractions that differ by less than this are the same (they are counts of frames over the same frame count).
SAME_FRACTION = 1e-9


@dataclass(frozen=True)
class SystemCost:
    """The finished runs of one system: how many, their CPU time (user + system, all threads; seconds) and their
    wall time (the system's process, seconds), summed and as the median of a run."""

    system: str
    n_runs: int
    cpu_s_total: float
    cpu_s_median: float
    runtime_s_total: float
    runtime_s_median: float


@dataclass(frozen=True)
class StudyCost:
    """The sweep's wall time (sum over its sessions, seconds; None for a sweep made before sessions were
    recorded), the sessions' worker counts and the CPUs of the machine they ran on, and the cost per system."""

    wall_s: float | None
    n_sessions: int
    workers: list[int]
    cpu_count: int | None
    systems: list[SystemCost]


@dataclass(frozen=True)
class Repeats:
    """The repeats of one arm on one dataset: whether they all ended with the same status and the same tracked
    and correct fractions, and the statuses they did end with."""

    arm_id: str
    dataset: str
    n_runs: int
    identical: bool
    statuses: list[str]
    tracked: list[float]


def study_cost(runs: Sequence[FinishedRun], sessions: Sequence[SweepSession]) -> StudyCost:
    """The cost of ``runs`` (in plan order) and the wall time of ``sessions``."""
    by_system: dict[str, list[FinishedRun]] = {}
    for r in runs:
        by_system.setdefault(r.plan.system, []).append(r)
    systems = []
    for system, group in by_system.items():
        cpu = np.array([run_metric(r, "cpu_s") for r in group])
        wall = np.array([run_metric(r, "runtime_s") for r in group])
        cpu, wall = cpu[np.isfinite(cpu)], wall[np.isfinite(wall)]
        systems.append(SystemCost(system, len(group), float(cpu.sum()), _median(cpu), float(wall.sum()),
                                  _median(wall)))
    return StudyCost(
        wall_s=float(sum(s.wall_s for s in sessions)) if sessions else None, n_sessions=len(sessions),
        workers=sorted({s.workers for s in sessions}), cpu_count=max((s.cpu_count for s in sessions), default=None),
        systems=systems,
    )


def _median(values: np.ndarray) -> float:
    return float(np.median(values)) if values.size else math.nan


def repeatability(runs: Sequence[FinishedRun]) -> list[Repeats]:
    """One :class:`Repeats` per arm x dataset with at least two finished runs, in plan order."""
    groups: dict[tuple[str, str], list[FinishedRun]] = {}
    for r in runs:
        groups.setdefault((r.plan.arm_id, r.plan.dataset), []).append(r)
    out = []
    for (arm_id, dataset), group in groups.items():
        if len(group) < 2:
            continue
        statuses = [run_status(r) for r in group]
        tracked = [run_metric(r, "tracked_fraction") for r in group]
        correct = [run_metric(r, "correct_fraction") for r in group]
        identical = len(set(statuses)) == 1 and _same(tracked) and _same(correct)
        out.append(Repeats(arm_id, dataset, len(group), identical, statuses, tracked))
    return out


def _same(values: list[float]) -> bool:
    finite = [v for v in values if math.isfinite(v)]
    if len(finite) not in (0, len(values)):
        return False
    return not finite or max(finite) - min(finite) < SAME_FRACTION


def hours(seconds: float) -> str:
    """``1 h 02 min 03 s`` (or ``2 min 03 s`` under an hour)."""
    s = int(round(seconds))
    h, rest = divmod(s, 3600)
    m, sec = divmod(rest, 60)
    return f"{h} h {m:02d} min {sec:02d} s" if h else f"{m} min {sec:02d} s"


def cost_section(cost: StudyCost, repeats: list[Repeats], datasets: dict[str, str]) -> Section:
    """The study's cost and repeatability as a report section; ``datasets`` maps a plan's dataset to its name."""
    sec = Section("Study: cost and repeatability")
    if cost.wall_s is None:
        sec.para("The sweep's wall time is unknown: it was made before sweeps recorded their sessions.")
    else:
        sec.para(f"The sweep took {hours(cost.wall_s)} of wall time in {cost.n_sessions} session(s) with "
                 f"{', '.join(map(str, cost.workers))} worker process(es) on a machine with {cost.cpu_count} CPUs "
                 "(sessions.jsonl of the sweep folder; the datasets' generation and the report are not in it).")
    rows = [[c.system, str(c.n_runs), fmt(c.cpu_s_total, 4), fmt(c.cpu_s_median, 3), fmt(c.runtime_s_total, 4),
             fmt(c.runtime_s_median, 3)] for c in cost.systems]
    sec.add_table(["system", "runs", "CPU s (sum)", "CPU s (median run)", "wall s (sum)", "wall s (median run)"],
                  rows)
    if repeats:
        n_same = sum(1 for r in repeats if r.identical)
        sec.para(f"{n_same} of {len(repeats)} arm x dataset groups repeated exactly (the same status and the same "
                 "tracked and correct fractions in every repeat): lockstep pacing leaves the repeats little "
                 "run-to-run variation to sample." if n_same else
                 f"None of the {len(repeats)} arm x dataset groups repeated exactly.")
        differ = [[r.arm_id, datasets.get(r.dataset, r.dataset), ", ".join(r.statuses),
                   ", ".join(fmt(t, 3) for t in r.tracked)] for r in repeats if not r.identical]
        if differ:
            sec.add_table(["arm", "dataset", "statuses", "tracked"], differ)
    return sec
