"""The paper's claims on tracking, as the experiment states them (``study.analogues`` and ``study.claims``):
which of the paper's datasets a synthetic dataset stands for, what the paper saw of an arm there, and whether
the arm's runs agree with it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from harness.experiments.config import StudyConfig
from harness.experiments.paper_claims import ParamBound
from harness.experiments.study.common import OUTCOMES, dataset_name
from harness.synth.catalog import catalog_preset

NO_CLAIM_STATED = "no claim stated in the experiment"
NO_COUNTERPART = "no counterpart in the paper"


def paper_analogue(dataset: str, study: StudyConfig) -> str | None:
    """The paper's dataset that ``dataset`` (a synthetic catalog entry) stands for in ``study.analogues``; None
    for any other."""
    preset = catalog_preset(dataset_name(dataset))
    return study.analogues.get(preset) if preset else None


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


def paper_claim(study: StudyConfig, system: str, analogue: str | None, params: dict[str, Any]
                ) -> tuple[str | None, str]:
    """What the paper saw of ``system`` with ``params`` on ``analogue``: (outcome, the paper's words), from the
    first of ``study.claims`` that matches; outcome "tracks", "partial" (tracked a small part, then lost), "fails"
    or None where the paper says nothing (or the experiment states no claim)."""
    if not study.claims and not study.analogues:
        return None, NO_CLAIM_STATED
    if analogue is None:
        return None, NO_COUNTERPART
    for claim in study.claims:
        if system in claim.system and (not claim.analogue or analogue in claim.analogue) and meets(
                system, params, claim.params):
            return claim.outcome, claim.quote
    return None, NO_CLAIM_STATED


def agreement(claim: str | None, statuses: Sequence[str], n_initialised: int = 0) -> str:
    """Whether the runs' outcomes agree with the paper's claim, judged on the runs with a system outcome:
    "tracks" agrees when at least half are ok, "fails" when none is, "partial" when none is but one initialised
    (``n_initialised`` runs tracked a frame); "n/a" without a claim or without a system outcome."""
    outcomes = [s for s in statuses if s in OUTCOMES]
    if claim is None:
        return "n/a (no claim)"
    if not outcomes:
        return "n/a (no run with a system outcome)"
    n_ok = sum(1 for s in outcomes if s == "ok")
    if claim == "tracks":
        return "agrees" if 2 * n_ok >= len(outcomes) else "differs"
    if claim == "partial":
        return "agrees" if n_ok == 0 and n_initialised > 0 else "differs"
    return "agrees" if n_ok == 0 else "differs"
