"""The paper's claims on tracking, as the experiment states them (``study.analogues`` and ``study.claims``):
which of the paper's datasets a synthetic dataset stands for, what the paper saw of an arm there, and whether
the arm's scenes agree with it.

**The rule** (:func:`rate_verdict`; test ``ok_rate``). The replicate is a scene: each scene of the family counts
once, ok when more than half of its runs with a system outcome are ok (initialised likewise), so reruns of one
scene (a system's own nondeterminism) never stand in for scenes. The claim states a rate: "tracks" is ok on most
scenes, "fails" ok on few, "partial" (tracked a part, then lost) initialised but not ok on most. The verdict comes
from the exact two-sided 95 % Clopper-Pearson interval of that share over the n scenes: it agrees when the interval
lies above :data:`CLAIM_RATE` (the share is a majority, at the exact binomial test's 2.5 % one-sided level),
differs when it lies below it ("tracks" contradicted by failing on most scenes), and cannot tell otherwise. Fewer
scenes than :func:`min_scenes` (6 at 95 %: 5 of 5 still leaves an interval reaching below one half) cannot decide
either way and read "cannot tell (n scenes)". Why this rule: a majority is the weakest reading of "tracks" a reviewer
accepts (the paper ran one sequence each), the interval is exact (no normal approximation at n = 10), and it can
come out either way: 10/10 agrees, 0/10 differs, 5/10 cannot tell."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from scipy import stats as sps

from harness.catalog.named import CATALOG
from harness.experiments.config import StudyConfig
from harness.experiments.paper_claims import PaperClaim, ParamBound
from harness.experiments.study.common import (
    AGREES,
    CANNOT_TELL,
    DIFFERS,
    OUTCOMES,
    ClaimVerdict,
    dataset_name,
    initialised,
    no_test,
    not_testable,
    status,
)
from harness.experiments.study.geometry import DatasetReference
from harness.experiments.study.testable import scene_label, untestable
from harness.experiments.sweep.sweepdir import FinishedRun
from harness.synth.embedded import catalog_preset

#: The share of scenes a claim on tracking speaks of: "tracks" is ok on more than this share of the scenes.
CLAIM_RATE = 0.5
#: Two-sided confidence of the Clopper-Pearson interval of a share over scenes.
CONFIDENCE = 0.95

NO_CLAIM_STATED = "no claim stated in the experiment"
NO_COUNTERPART = "no counterpart in the paper"


def paper_analogue(dataset: str, study: StudyConfig) -> str | None:
    """The paper's dataset that ``dataset`` (a synthetic catalog entry) stands for in ``study.analogues``; None
    for any other."""
    preset = catalog_preset(dataset_name(dataset))
    return study.analogues.get(preset) if preset else None


def analogue_environment(analogue: str | None) -> str | None:
    """What the paper's dataset ``analogue`` (a ``study.analogues`` value) films, read from the catalog entries the
    paper names so (``paper_name``); None when no entry has that name or the entries disagree."""
    environments = {e.environment for e in CATALOG.values() if analogue is not None and e.paper_name == analogue}
    return environments.pop() if len(environments) == 1 else None


def preset_analogue(preset: str | None, study: StudyConfig) -> str | None:
    """The paper's dataset a generator preset stands for; None for one the study does not map."""
    return study.analogues.get(preset) if preset else None


def param_value(system: str, params: dict[str, Any], name: str) -> Any:
    """The arm's value of ``name``: as set, else the system's default (None when neither is known)."""
    if name in params:
        return params[name]
    from harness.run.systems import registry

    runner = registry().get(system)
    field = runner.Params.model_fields.get(name) if runner is not None else None
    return None if field is None else field.default


def meets(system: str, params: dict[str, Any], bounds: dict[str, ParamBound]) -> bool:
    """Every condition of ``bounds`` holds on the arm's values (:func:`param_value`)."""
    return all(bound.holds(param_value(system, params, name)) for name, bound in bounds.items())


def matching_claim(study: StudyConfig, system: str, analogue: str | None, params: dict[str, Any]
                   ) -> PaperClaim | None:
    """The first of ``study.claims`` that speaks of ``system`` with ``params`` on ``analogue``; None for none."""
    if analogue is None:
        return None
    for claim in study.claims:
        if system in claim.system and (not claim.analogue or analogue in claim.analogue) and meets(
                system, params, claim.params):
            return claim
    return None


def paper_claim(study: StudyConfig, system: str, analogue: str | None, params: dict[str, Any]
                ) -> tuple[str | None, str]:
    """What the paper saw of ``system`` with ``params`` on ``analogue``: (outcome, the paper's words), from the
    first of ``study.claims`` that matches; outcome "tracks", "partial" (tracked a small part, then lost), "fails"
    or None where the paper says nothing (or the experiment states no claim)."""
    if not study.claims and not study.analogues:
        return None, NO_CLAIM_STATED
    if analogue is None:
        return None, NO_COUNTERPART
    claim = matching_claim(study, system, analogue, params)
    return (claim.outcome, claim.quote) if claim is not None else (None, NO_CLAIM_STATED)


@dataclass(frozen=True)
class SceneOutcome:
    """One scene of an arm: its runs with a system outcome, how many were ok and initialised, and whether the
    scene counts as ok / initialised (more than half of those runs)."""

    scene: str
    n_runs: int
    n_ok: int
    n_initialised: int

    @property
    def ok(self) -> bool:
        return 2 * self.n_ok > self.n_runs

    @property
    def initialised(self) -> bool:
        return 2 * self.n_initialised > self.n_runs


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The exact two-sided interval of a binomial share k/n (Clopper & Pearson 1934): Beta quantiles at
    (1 - confidence) / 2 either side; (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    tail = (1.0 - confidence) / 2.0
    low = 0.0 if k == 0 else float(sps.beta.ppf(tail, k, n - k + 1))
    high = 1.0 if k == n else float(sps.beta.ppf(1.0 - tail, k + 1, n - k))
    return low, high


def min_scenes(rate: float = CLAIM_RATE, confidence: float = CONFIDENCE) -> int:
    """The fewest scenes on which an all-or-nothing outcome can put the interval past ``rate`` on both sides."""
    tail = (1.0 - confidence) / 2.0
    return max(math.floor(math.log(tail) / math.log(max(rate, 1.0 - rate))) + 1, 1)


def _share(claim: str, scenes: Sequence[SceneOutcome]) -> tuple[int, str, str]:
    """(scenes with the claimed outcome, what it counts, the contradicting outcome) of ``claim``."""
    if claim == "tracks":
        return sum(s.ok for s in scenes), "ok", "ok on fewer than half of the scenes"
    if claim == "partial":
        return (sum(s.initialised and not s.ok for s in scenes), "initialised but not ok",
                "tracking to the end or never starting on most scenes")
    return sum(not s.ok for s in scenes), "not ok", "ok on more than half of the scenes"


def contradiction(claim: str) -> str:
    """The outcome that would contradict an outcome claim, in the rule's own words."""
    return _share(claim, [])[2]


def rate_verdict(claim: str | None, scenes: Sequence[SceneOutcome], *, confidence: float = CONFIDENCE) -> ClaimVerdict:
    """The module docstring's rule on the scenes (those with a run with a system outcome); "no test" without a
    claim or without such a scene."""
    if claim is None:
        return no_test("the paper says nothing of this arm here")
    judged = [s for s in scenes if s.n_runs]
    if not judged:
        return no_test("no scene with a run with a system outcome")
    n = len(judged)
    k, what, _ = _share(claim, judged)
    low, high = clopper_pearson(k, n, confidence)
    text = (f"{what} on {k} of {n} scene(s), {100 * confidence:g} % interval [{low:.2f}, {high:.2f}] against "
            f"{CLAIM_RATE:g}")
    if n < min_scenes(CLAIM_RATE, confidence):
        return ClaimVerdict(f"{CANNOT_TELL} ({n} scene{'s' if n != 1 else ''})",
                       f"{text}; fewer than {min_scenes(CLAIM_RATE, confidence)} scenes cannot decide")
    if low > CLAIM_RATE:
        return ClaimVerdict(AGREES, text)
    if high < CLAIM_RATE:
        return ClaimVerdict(DIFFERS, text)
    return ClaimVerdict(CANNOT_TELL, text)


def scene_outcomes(group: Sequence[FinishedRun]) -> list[SceneOutcome]:
    """One :class:`SceneOutcome` per scene of ``group`` (an arm's runs), counting the runs with a system outcome."""
    by_scene: dict[str, list[FinishedRun]] = {}
    for r in group:
        by_scene.setdefault(r.plan.dataset, []).append(r)
    out = []
    for scene_runs in by_scene.values():
        judged = [r for r in scene_runs if status(r) in OUTCOMES]
        out.append(SceneOutcome(scene_label(scene_runs[0]), len(judged), sum(status(r) == "ok" for r in judged),
                                sum(initialised(r) for r in judged)))
    return out


def claim_verdict(claim: PaperClaim | None, kind: str | None, scenes: list[SceneOutcome], group: list[FinishedRun],
                   refs: dict[str, DatasetReference]) -> tuple[str, str, ClaimVerdict]:
    """(test, contradicting outcome, verdict) of the arm's claim on its scenes: not testable by the rules of
    :mod:`harness.experiments.study.testable`, else :func:`rate_verdict`."""
    if claim is None or kind is None:
        return "none", "-", rate_verdict(None, scenes)
    contra = claim.contradicted_by or contradiction(kind)
    reason = untestable(claim, list(dict.fromkeys(r.plan.dataset for r in group)), refs, group)
    if reason is not None:
        return claim.test.value, contra, not_testable(reason)
    return claim.test.value, contra, rate_verdict(kind, scenes)
