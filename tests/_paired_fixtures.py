"""Finished runs of several arms on several scenes of a family, built as records (no system runs): the study's
paired comparisons are tested on these."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from harness.experiments.sweep.sweepdir import FinishedRun, PlanEntry, SweepRun
from harness.run.model import RunRecord


def scene_run(system: str, scene: int, *, status: str = "ok", tracked: float = 1.0, params: dict[str, Any] | None = None,
              repeat: int = 0, family: str = "synthetic_trail", **metrics: float) -> FinishedRun:
    """One finished run of ``system`` (with ``params``, all varied) on scene ``seed<scene>`` of ``family``."""
    params = dict(params or {})
    label = ",".join(f"{k}={v}" for k, v in params.items()) or "default"
    dataset = f"/scenes/{family}_seed{scene}_0000"
    key = f"{system}-{label}-{family}-{scene}-{repeat}"
    plan = PlanEntry(key=key, arm_id=f"{system}/{family}/{label}", repeat=repeat, system=system, dataset=dataset,
                     params=params, varied=tuple(params), family=family, scene=f"seed{scene}")
    record = RunRecord(run_id=key, key=key, run_dir=Path("runs") / key, status=status,
                       metrics={"tracked_fraction": tracked, **metrics}, params=params, system=system,
                       dataset=dataset, repeat=repeat)
    return FinishedRun(plan, record)


def as_sweep(runs: list[FinishedRun]) -> list[SweepRun]:
    return [SweepRun(r.plan, r.record) for r in runs]
