"""When the data cannot contradict a claim: the rules that make a verdict "not testable here: REASON", decided
in code from the systems' declarations and the scenes, never by hand.

- **loop closure** claimed of a system that has none: its runner declares it
  (:attr:`harness.run.declaration.SystemDeclaration.loop_closure`, ``closes`` False: a visual odometry such as DSO
  cannot close a loop, so "did not close the loop" cannot come out any other way);
- **a duration**: a claim about a window of time (``window_s``, e.g. "less than 1 minute" is 60 s) judged on clips
  shorter than the window: the clip ends before the claim could be contradicted;
- **what the scenes lack**: a claim that needs ground truth or GPS (``needs``) on a family whose scenes have none.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from harness.errors import HarnessError
from harness.experiments.paper_claims import Falsifiable
from harness.experiments.study.common import dataset_name
from harness.experiments.study.geometry import DatasetReference
from harness.experiments.sweep.sweepdir import FinishedRun
from harness.run.folder import RunFolder
from harness.synth.embedded import read_generator_params


def clip_duration_s(dataset: str, runs: Sequence[FinishedRun] = ()) -> float:
    """The clip's duration (s): frames / fps from the generator's manifest of the scene, else from a run's
    frames.csv (the span of its timestamps plus one frame period); NaN when neither can say."""
    params = read_generator_params(Path(dataset))
    if params is not None and params.fps > 0:
        return params.frames / params.fps
    for run in runs:
        try:
            t = RunFolder(Path(run.record.run_dir)).frames().timestamps_s
        except HarnessError:
            continue
        if len(t) >= 2:
            span = float(t[-1] - t[0])
            return span * len(t) / (len(t) - 1)
    return math.nan


def closes_loops(system: str) -> tuple[bool | None, str]:
    """(whether ``system`` can close a loop: True, False, or None when not known, the declaration's source)."""
    from harness.run.systems import registry

    runner = registry().get(system)
    out = runner.declaration.loop_closure if runner is not None else None
    if out is None:
        return None, "what it prints on a loop closure is not known"
    return out.closes, out.source


def loop_reason(system: str, name: str | None = None) -> str | None:
    """Why a loop-closure claim of ``system`` is not testable: it declares no loop closure; None otherwise."""
    closes, source = closes_loops(system)
    if closes is False:
        return f"{name or system} has no loop closure ({source}), so it cannot close a loop whatever the data"
    return None


def window_reason(window_s: float | None, clips_s: Sequence[float]) -> str | None:
    """Why a claim about a duration of ``window_s`` is not testable on clips of ``clips_s`` (s): the longest clip
    is shorter than the window; None when a clip is long enough (or the claim names no window)."""
    if window_s is None:
        return None
    known = [c for c in clips_s if math.isfinite(c)]
    if not known:
        return f"the claim is about {window_s:g} s and the clips' duration is not known"
    longest = max(known)
    if longest < window_s:
        return f"the claim is about {window_s:g} s and the clips last {longest:.3g} s"
    return None


def needs_reason(needs: Sequence[str], refs: Sequence[DatasetReference | None]) -> str | None:
    """Why a claim that ``needs`` ground truth or GPS is not testable on scenes with references ``refs``: none of
    them has it; None when one does."""
    have = {"ground_truth": any(r is not None and r.kind == "ground truth" for r in refs),
            "gps": any(r is not None and r.gps_xyz is not None and len(r.gps_xyz) for r in refs)}
    missing = [n.replace("_", " ") for n in needs if not have.get(n, False)]
    return f"the scenes have no {' and no '.join(missing)}" if missing else None


def untestable(claim: Falsifiable | None, scenes: Sequence[str], refs: dict[str, DatasetReference],
               runs: Sequence[FinishedRun] = ()) -> str | None:
    """Why ``claim`` cannot be contradicted on ``scenes`` (dataset paths; ``refs`` their references, ``runs``
    their runs for the clip duration): the window and needs rules above; None when it can."""
    if claim is None:
        return None
    clips = [clip_duration_s(s, [r for r in runs if r.plan.dataset == s]) for s in scenes]
    return window_reason(claim.window_s, clips) or needs_reason(claim.needs, [refs.get(s) for s in scenes])


def scene_label(run: FinishedRun) -> str:
    """The run's scene in its family (``plan.scene``; a plan without one: the dataset's folder name)."""
    return run.plan.scene or dataset_name(run.plan.dataset)


def family_of(run: FinishedRun) -> str:
    """The run's scene family (``plan.family``; a plan without one: its dataset)."""
    return run.plan.family or run.plan.dataset


def median_or_nan(values: Sequence[float]) -> float:
    """The median of the finite values; NaN without one."""
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else math.nan
