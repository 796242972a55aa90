"""Loop closure on an out-and-back dataset, read from each system's own output.

What each wrapped system prints or records when it closes a loop, from its pinned sources:

- ORB-SLAM2 (``src/LoopClosing.cc``): ``LoopClosing::CorrectLoop`` prints ``Loop detected!`` before it fuses the
  matched map points and optimises the essential graph; it runs only after ``DetectLoop`` and ``ComputeSim3``
  accepted a candidate.
- ORB-SLAM3 (the pyorbslam3 wheel, ORB-SLAM3 v1.0 ``LoopClosing::Run``): ``*Loop detected`` once a candidate has
  held over three keyframes (then ``CorrectLoop``; an inertial map may reject it with ``BAD LOOP!!!``), and
  ``*Merge detected`` when the current map is merged with an earlier one at a place seen before.
  ``PR: Loop detected with Reffine Sim3`` is an intermediate check, not a closure.
- DSO and SVO are visual odometry: their sources have no place recognition and no loop closure (DSO's README:
  "a pure visual odometry"), so they cannot close a loop.
- LSD-SLAM adds loop closures as keyframe-graph constraints; it prints them one by one only with
  ``printConstraintSearchInfo`` (off in the build), its final ``Added N constraints`` counts near and far
  constraints alike, and the driver writes no keyframe graph: its output cannot say whether it closed a loop.

A loop on an out-and-back path can only close once the run tracks past the turn onto the return leg.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.errors import HarnessError
from harness.experiments.document import Section
from harness.experiments.runframes import runs_by_dataset
from harness.experiments.study import DatasetReference, dataset_name, paper_analogue
from harness.experiments.study_findings.common import AGREES, CANNOT_TELL, DIFFERS, NO_CLAIM, Verdict
from harness.experiments.sweepdir import FinishedRun
from harness.formats.run_frames import read_run_frames
from harness.traj.tracking import split_segments


@dataclass(frozen=True)
class LoopOutput:
    """What a system prints when it recognises a place it has mapped (``closes`` None: its output cannot say)."""

    closes: bool | None
    patterns: tuple[str, ...]
    source: str


LOOP_OUTPUT: dict[str, LoopOutput] = {
    "orbslam2": LoopOutput(True, (r"Loop detected!",), "prints 'Loop detected!' (LoopClosing::CorrectLoop)"),
    "orbslam3": LoopOutput(True, (r"\*Loop detected", r"\*Merge detected"),
                           "prints '*Loop detected' or '*Merge detected' (LoopClosing::Run)"),
    "dso": LoopOutput(False, (), "visual odometry: no loop closure in the system"),
    "svo": LoopOutput(False, (), "visual odometry: no loop closure in the system"),
    "lsd_slam": LoopOutput(None, (), "loop constraints are not printed one by one and no keyframe graph is "
                                     "written"),
}
#: The systems the paper says did not recognise previously visited places.
PAPER_SYSTEMS = ("orbslam2", "dso")
_SYSTEM_LOG = re.compile(r"===== system (?:stdout|stderr) =====\n(.*?)(?=\n===== |\Z)", re.S)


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


def system_output(run_dir: Path) -> str | None:
    """The system's stdout and stderr: the sections of log.txt, else work/stdout.log and work/stderr.log; None
    when neither is there."""
    from harness.run.schema import LOG, WORK

    log = run_dir / LOG
    if log.is_file():
        return "\n".join(_SYSTEM_LOG.findall(log.read_text(errors="replace")))
    parts = [p.read_text(errors="replace") for p in (run_dir / WORK / "stdout.log", run_dir / WORK / "stderr.log")
             if p.is_file()]
    return "\n".join(parts) if parts else None


def count_closures(system: str, text: str) -> tuple[int, list[str]]:
    """Closure messages of ``system`` in ``text`` and the first few lines that hold one."""
    out = LOOP_OUTPUT.get(system)
    if out is None or not out.patterns:
        return 0, []
    lines = [ln.strip() for ln in text.splitlines() if any(re.search(p, ln) for p in out.patterns)]
    return len(lines), lines[:3]


def loop_run(run: FinishedRun, turn_s: float) -> LoopRun:
    text = system_output(Path(run.record.run_dir))
    n, examples = count_closures(run.plan.system, text) if text is not None else (0, [])
    back, spans = 0, False
    try:
        frames = read_run_frames(Path(run.record.run_dir))
        t = frames.timestamps_s
        back = int(np.sum(frames.valid & (t > turn_s)))
        spans = any(t[idx[0]] < turn_s < t[idx[-1]] for idx in split_segments(frames.segment, frames.valid)
                    if len(idx))
    except HarnessError:
        pass
    status = str(getattr(run.record.status, "value", run.record.status))
    return LoopRun(run.plan.arm_id, run.plan.repeat, status, back, spans, n if text is not None else None, examples)


def loop_verdict(system: str, runs: Sequence[LoopRun]) -> tuple[str, Verdict]:
    """(whether the system closed the loop: yes / no / unknown, the verdict on the paper's "neither recognised a
    previously visited location"; n/a for a system the paper does not name)."""
    out = LOOP_OUTPUT.get(system)
    claim = system in PAPER_SYSTEMS
    if out is None or out.closes is None:
        why = out.source if out is not None else "what it prints on a loop closure is not known"
        return "unknown", Verdict(CANNOT_TELL if claim else NO_CLAIM, why)
    if not out.closes:
        return "no (cannot)", Verdict(AGREES if claim else NO_CLAIM, out.source)
    read = [r for r in runs if r.closures is not None]
    closed = [r for r in read if r.closures]
    back = [r for r in read if r.return_frames > 0]
    if closed:
        closed_text = f"yes, in {len(closed)} of {len(read)} run(s)"
        return closed_text, Verdict(DIFFERS if claim else NO_CLAIM, f"{sum(r.closures or 0 for r in closed)} closure "
                                    f"message(s), e.g. {closed[0].examples[0]!r}")
    if not read:
        return "unknown", Verdict(CANNOT_TELL if claim else NO_CLAIM, "no run left its system output")
    if not back:
        return "no", Verdict(CANNOT_TELL if claim else NO_CLAIM,
                             "no run tracked past the turn, where a loop could close")
    return "no", Verdict(AGREES if claim else NO_CLAIM, f"no closure message in {len(read)} run(s); {len(back)} "
                         f"tracked the return leg, {sum(r.one_map_both_legs for r in back)} in one map")


def loop_rows(runs: Sequence[FinishedRun], refs: dict[str, DatasetReference], systems: Sequence[str]) -> list[LoopRow]:
    """Per out-and-back dataset (a turn time in ``refs``) and system with finished runs there."""
    out = []
    for dataset, group in runs_by_dataset(runs).items():
        ref = refs.get(dataset)
        if ref is None or ref.turn_s is None:
            continue
        for system in systems:
            mine = [loop_run(r, ref.turn_s) for r in group if r.plan.system == system]
            if not mine:
                continue
            closed, v = loop_verdict(system, mine)
            source = LOOP_OUTPUT[system].source if system in LOOP_OUTPUT else "unknown"
            out.append(LoopRow(system, dataset_name(dataset), paper_analogue(dataset), ref.turn_s, mine, source,
                               closed, v.verdict, v.why))
    return out


def loop_section(rows: list[LoopRow]) -> Section:
    sec = Section("Study: loop closure on the out-and-back datasets")
    sec.para("Whether each system closed the loop, read from its own output (the system stdout and stderr kept in "
             "log.txt): the message each system's source prints when it closes a loop. The paper: neither "
             "ORB-SLAM2 nor DSO recognised previously visited locations. A forward-looking camera on an "
             "out-and-back path sees the return leg from the other side, so most places look new; the turn is "
             "where views overlap.")
    if not rows:
        sec.para("No dataset of the sweep is out-and-back (no turning point on its reference).")
        return sec
    header = ["system", "dataset", "paper's dataset", "runs", "tracked past the turn", "one map over both legs",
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
