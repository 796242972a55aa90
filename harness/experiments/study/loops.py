"""Loop closure on an out-and-back dataset, read from each system's own output.

What each wrapped system prints or records when it closes a loop is declared on its runner
(:attr:`harness.run.declaration.SystemDeclaration.loop_closure`, from its pinned sources): the messages of a
system that closes loops, that a visual odometry system cannot, or that its output cannot say. The systems the
paper says did not recognise previously visited places are the experiment's (``study.loop_closure``).

A loop on an out-and-back path can only close once the run tracks past the turn onto the return leg.

The claim (test ``output``) is contradicted by a closure message in the output of a run of a named system. Of a
system that has no loop closure (a visual odometry such as DSO) the claim cannot come out any other way: it is
"not testable here" (:func:`harness.experiments.study.testable.loop_reason`), never "agrees".
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.errors import HarnessError
from harness.experiments.config import StudyConfig
from harness.experiments.document import Section
from harness.experiments.paper_claims import SystemsClaim
from harness.experiments.study.claims import paper_analogue
from harness.experiments.study.common import (
    AGREES,
    CANNOT_TELL,
    DIFFERS,
    NO_CLAIM,
    ClaimVerdict,
    dataset_name,
    not_testable,
)
from harness.experiments.study.geometry import DatasetReference
from harness.experiments.study.testable import family_of, loop_reason
from harness.experiments.sweep.sweepdir import FinishedRun
from harness.run.declaration import LoopClosureOutput
from harness.run.folder import RunFolder
from harness.traj.tracking import split_segments


def loop_output(system: str) -> LoopClosureOutput | None:
    """What ``system``'s runner declares it prints on a loop closure; None for one not known."""
    from harness.run.systems import registry

    runner = registry().get(system)
    return runner.declaration.loop_closure if runner is not None else None


#: What contradicts "did not recognise previously visited locations", unless the experiment states it.
CONTRADICTED_BY = "a closure message in the output of a run of a named system"


@dataclass(frozen=True)
class LoopRun:
    """One run on an out-and-back dataset: frames tracked after the turn, whether one map segment spans the turn,
    and the closure messages counted in its system output (None: no system output to read)."""

    arm_id: str
    repeat: int
    status: str
    return_frames: int
    one_map_both_legs: bool
    closures: int | None
    examples: list[str]


@dataclass(frozen=True)
class LoopRow:
    system: str
    dataset: str
    analogue: str | None
    turn_s: float
    runs: list[LoopRun]
    output: str
    closed: str
    verdict: str
    why: str


def count_closures(system: str, text: str) -> tuple[int, list[str]]:
    """Closure messages of ``system`` in ``text`` and the first few lines that hold one."""
    out = loop_output(system)
    if out is None or not out.patterns:
        return 0, []
    lines = [ln.strip() for ln in text.splitlines() if any(re.search(p, ln) for p in out.patterns)]
    return len(lines), lines[:3]


def loop_run(run: FinishedRun, turn_s: float) -> LoopRun:
    text = RunFolder(Path(run.record.run_dir)).system_output()
    n, examples = count_closures(run.plan.system, text) if text is not None else (0, [])
    back, spans = 0, False
    try:
        frames = RunFolder(Path(run.record.run_dir)).frames()
        t = frames.timestamps_s
        back = int(np.sum(frames.valid & (t > turn_s)))
        spans = any(t[idx[0]] < turn_s < t[idx[-1]] for idx in split_segments(frames.segment, frames.valid)
                    if len(idx))
    except HarnessError:
        pass
    status = str(getattr(run.record.status, "value", run.record.status))
    return LoopRun(run.plan.arm_id, run.plan.repeat, status, back, spans, n if text is not None else None, examples)


def loop_verdict(system: str, runs: Sequence[LoopRun], paper: SystemsClaim | None) -> tuple[str, ClaimVerdict]:
    """(whether the system closed the loop: yes / no / unknown, the verdict on the paper's claim ``paper`` that
    its systems did not recognise a previously visited location; n/a for a system the claim does not name)."""
    out = loop_output(system)
    claim = paper is not None and system in paper.systems
    if out is None or out.closes is None:
        why = out.source if out is not None else "what it prints on a loop closure is not known"
        return "unknown", ClaimVerdict(CANNOT_TELL if claim else NO_CLAIM, why)
    if not out.closes:
        reason = loop_reason(system) or out.source
        return "no (cannot)", not_testable(reason) if claim else ClaimVerdict(NO_CLAIM, out.source)
    read = [r for r in runs if r.closures is not None]
    closed = [r for r in read if r.closures]
    back = [r for r in read if r.return_frames > 0]
    if closed:
        closed_text = f"yes, in {len(closed)} of {len(read)} run(s)"
        n_closures = sum(r.closures or 0 for r in closed)
        return closed_text, ClaimVerdict(DIFFERS if claim else NO_CLAIM,
                                         f"{n_closures} closure message(s), e.g. {closed[0].examples[0]!r}")
    if not read:
        return "unknown", ClaimVerdict(CANNOT_TELL if claim else NO_CLAIM, "no run left its system output")
    if not back:
        return "no", ClaimVerdict(CANNOT_TELL if claim else NO_CLAIM,
                             "no run tracked past the turn, where a loop could close")
    return "no", ClaimVerdict(AGREES if claim else NO_CLAIM, f"no closure message in {len(read)} run(s); {len(back)} "
                         f"tracked the return leg, {sum(r.one_map_both_legs for r in back)} in one map")


def loop_rows(runs: Sequence[FinishedRun], refs: dict[str, DatasetReference], systems: Sequence[str],
              study: StudyConfig) -> list[LoopRow]:
    """Per scene family with out-and-back scenes (a turn time in ``refs``) and system with finished runs there:
    every run of the system on those scenes, each judged against its own scene's turn (``turn_s`` of the row: the
    first scene's)."""
    families: dict[str, list[tuple[FinishedRun, float]]] = {}
    for r in runs:
        ref = refs.get(r.plan.dataset)
        if ref is not None and ref.turn_s is not None:
            families.setdefault(family_of(r), []).append((r, ref.turn_s))
    out = []
    for family, group in families.items():
        for system in systems:
            mine = [loop_run(r, turn) for r, turn in group if r.plan.system == system]
            if not mine:
                continue
            closed, v = loop_verdict(system, mine, study.loop_closure)
            declared = loop_output(system)
            source = declared.source if declared is not None else "unknown"
            out.append(LoopRow(system, dataset_name(family), paper_analogue(family, study), group[0][1], mine, source,
                               closed, v.verdict, v.why))
    return out


def loop_section(rows: list[LoopRow], study: StudyConfig) -> Section:
    sec = Section("Study: loop closure on the out-and-back datasets")
    paper = study.loop_closure
    words = (f"{', '.join(paper.systems)}: {paper.quote}" if paper is not None
             else "no claim on loop closure stated in the experiment")
    sec.para("Whether each system closed the loop, read from its own output (the system stdout and stderr kept in "
             "log.txt): the message each system's source prints when it closes a loop. The paper: "
             f"{words}. Contradicted by: "
             f"{(paper.contradicted_by if paper is not None else None) or CONTRADICTED_BY}; test: output. A system "
             "without loop closure (a visual odometry) cannot contradict it: not testable here. A forward-looking "
             "camera on an "
             "out-and-back path sees the return leg from the other side, so most places look new; the turn is "
             "where views overlap.")
    if not rows:
        sec.para("No dataset of the sweep is out-and-back (no turning point on its reference).")
        return sec
    header = ["system", "family", "paper's dataset", "runs", "tracked past the turn", "one map over both legs",
              "what it prints on a closure", "closed the loop", "verdict"]
    sec.add_table(header, [[
        r.system, r.dataset, r.analogue or "-", str(len(r.runs)), str(sum(x.return_frames > 0 for x in r.runs)),
        str(sum(x.one_map_both_legs for x in r.runs)), r.output, r.closed, f"{r.verdict}: {r.why}",
    ] for r in rows])  # fmt: skip
    closers = sorted({r.system for r in rows if r.closed.startswith("yes")})
    unknown = sorted({r.system for r in rows if r.closed == "unknown"})
    sec.para("Closed a loop: " + (", ".join(closers) if closers else "no system whose output can say")
             + (f"; cannot tell for {', '.join(unknown)}." if unknown else "."))
    return sec
