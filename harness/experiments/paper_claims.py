"""The paper's claims as an experiment states them (``study:`` of the experiment file, each with the paper's
words): what it saw of each system on each of its datasets, of the return legs, loop closure, map density, the
ground and the families of methods. Read by :mod:`harness.experiments.study`; pydantic, ``extra="forbid"``.

Every claim names the outcome that would contradict it (``contradicted_by``) and the test that decides
(``test``, one of :class:`ClaimTest`); what it needs of the scenes (``needs``: ground truth, GPS) and, for a claim
about a duration, the window it speaks of (``window_s``). A claim the data cannot contradict is "not testable
here", by the rules of :mod:`harness.experiments.study.testable`."""

from __future__ import annotations

from enum import Enum
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

Outcome = Literal["tracks", "partial", "fails"]
Need = Literal["ground_truth", "gps"]


class ClaimTest(str, Enum):
    """The test that decides a claim, over the scenes of a family (the replicate is a scene)."""

    OK_RATE = "ok_rate"  # the share of scenes with the outcome, its exact Clopper-Pearson interval against a rate
    PAIRED = "paired"  # the exact Wilcoxon signed-rank test over scenes of a paired per-scene difference
    EQUIVALENCE = "equivalence"  # a paired interval over scenes inside a stated margin ("no difference")
    THRESHOLD = "threshold"  # a measured value (with its interval) against a stated threshold
    OUTPUT = "output"  # what the system's own output says (e.g. its loop-closure messages)


class Falsifiable(BaseModel):
    """What every claim states beside the paper's words: the outcome that would contradict it, the test that
    decides, what the scenes must have and (for a claim about a duration) its window."""

    model_config = ConfigDict(extra="forbid")

    contradicted_by: str | None = Field(
        None, description="The outcome that would contradict the claim, in words (unset: the rule's own wording)."
    )
    needs: list[Need] = Field(
        default_factory=list, description="What the scenes must have for the claim to be testable (ground_truth, "
        "gps); a family whose scenes lack it reads 'not testable here'."
    )
    window_s: float | None = Field(
        None, gt=0, description="A claim about a duration (e.g. 'less than 1 minute': 60): clips shorter than "
        "this cannot contradict it and read 'not testable here'."
    )


def _names(value: Any) -> Any:
    """A name or a list of names, as a list."""
    return [value] if isinstance(value, str) else value


class ParamBound(BaseModel):
    """A condition on one system parameter: the arm's value (the system's default where the arm leaves it unset)
    lies below ``below`` and at or above ``at_least`` (either may be left out)."""

    model_config = ConfigDict(extra="forbid")

    below: float | None = Field(None, description="The value is below this.")
    at_least: float | None = Field(None, description="The value is at least this.")

    def holds(self, value: Any) -> bool:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        return (self.below is None or value < self.below) and (self.at_least is None or value >= self.at_least)


class SystemArm(BaseModel):
    """A system at the parameter values the paper ran it with (the arms that set exactly these values)."""

    model_config = ConfigDict(extra="forbid")

    system: str = Field(..., description="Registered system name.")
    params: dict[str, Any] = Field(default_factory=dict, description="Parameter -> the paper's value.")

    def label(self) -> str:
        """``system k=v,...`` (the system alone without values)."""
        return " ".join([self.system, ",".join(f"{k}={v}" for k, v in self.params.items())]).strip()


class PaperClaim(Falsifiable):
    """What the paper saw of ``system`` on ``analogue`` (its dataset a synthetic preset stands for), in its words;
    the first claim of ``study.claims`` that matches an arm is the arm's claim. Judged by ``ok_rate`` over the
    family's scenes (:func:`harness.experiments.study.claims.rate_verdict`)."""

    system: list[str] = Field(..., min_length=1, description="Registered system name(s) the claim is about.")
    analogue: list[str] = Field(
        default_factory=list, description="The paper's dataset(s) it holds on (`analogues` values); none: any."
    )
    params: dict[str, ParamBound] = Field(
        default_factory=dict, description="Conditions on the arm's parameters (e.g. n_features: {below: 3000})."
    )
    outcome: Outcome | None = Field(
        None, description="tracks, partial (a small part tracked, then lost) or fails; unset: the paper says "
        "nothing of it, and `quote` says why."
    )
    quote: str = Field(..., min_length=1, description="The paper's words.")
    test: Literal[ClaimTest.OK_RATE] = Field(ClaimTest.OK_RATE, description="ok_rate: the share of scenes.")

    _list = field_validator("system", "analogue", mode="before")(_names)


class LegClaim(Falsifiable):
    """The paper's words on a system's return leg (Fig. 2b) and the return/outbound scale ratio below which they
    hold."""

    system: str = Field(..., description="Registered system name.")
    ratio_below: float = Field(..., gt=0, description="The words hold for a ratio below this.")
    reading: str = Field(..., description="What the threshold means (e.g. 10 % shorter).")
    quote: str = Field(..., min_length=1, description="The paper's words.")
    test: Literal[ClaimTest.THRESHOLD] = Field(ClaimTest.THRESHOLD, description="threshold: the ratio's interval.")


class SystemsClaim(Falsifiable):
    """A claim of the paper about some of the systems, in its words."""

    systems: list[str] = Field(..., min_length=1, description="Registered system names the claim is about.")
    quote: str = Field(..., min_length=1, description="The paper's words.")
    test: ClaimTest | None = Field(
        None, description="The test that decides it; unset: the usual one of its kind (loop closure: output; the "
        "ground: paired)."
    )

    _list = field_validator("systems", mode="before")(_names)


class DensityClaim(Falsifiable):
    """The paper's claim that ``denser``'s map holds more points per metre of path than ``than``'s (Fig. 2c),
    judged paired by scene (the per-scene log density ratio, Wilcoxon over scenes)."""

    denser: str = Field(..., description="Registered system name of the denser map.")
    than: str = Field(..., description="Registered system name it is compared with (each of its arms).")
    quote: str = Field(..., min_length=1, description="The paper's words.")
    test: Literal[ClaimTest.PAIRED] = Field(ClaimTest.PAIRED, description="paired: Wilcoxon over scenes.")


class FamilyClaim(Falsifiable):
    """The families of methods (the paper's Sec. III-C) and its claim on feature-based against direct: "no
    difference", judged by equivalence (the paired interval inside +-``margin``), never by a p above alpha."""

    systems: dict[str, Literal["feature-based", "direct", "semi-direct"]] = Field(
        ..., description="Registered system name -> its family."
    )
    pair: tuple[SystemArm, SystemArm] | None = Field(
        None, description="The paper's own pair (feature-based first), compared beside the families."
    )
    quote: str = Field(..., min_length=1, description="The paper's words.")
    margin: float = Field(
        0.2, gt=0, description="No difference: the interval of the difference (ok rate, tracked fraction; 0..1) "
        "lies inside +-margin."
    )
    test: Literal[ClaimTest.EQUIVALENCE] = Field(ClaimTest.EQUIVALENCE, description="equivalence within margin.")
