"""The paper's claims as an experiment states them (``study:`` of the experiment file, each with the paper's
words): what it saw of each system on each of its datasets, of the return legs, loop closure, map density, the
ground and the families of methods. Read by :mod:`harness.experiments.study`; pydantic, ``extra="forbid"``."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

Outcome = Literal["tracks", "partial", "fails"]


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


class PaperClaim(BaseModel):
    """What the paper saw of ``system`` on ``analogue`` (its dataset a synthetic preset stands for), in its words;
    the first claim of ``study.claims`` that matches an arm is the arm's claim."""

    model_config = ConfigDict(extra="forbid")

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

    _list = field_validator("system", "analogue", mode="before")(_names)


class LegClaim(BaseModel):
    """The paper's words on a system's return leg (Fig. 2b) and the return/outbound scale ratio below which they
    hold."""

    model_config = ConfigDict(extra="forbid")

    system: str = Field(..., description="Registered system name.")
    ratio_below: float = Field(..., gt=0, description="The words hold for a ratio below this.")
    reading: str = Field(..., description="What the threshold means (e.g. 10 % shorter).")
    quote: str = Field(..., min_length=1, description="The paper's words.")


class SystemsClaim(BaseModel):
    """A claim of the paper about some of the systems, in its words."""

    model_config = ConfigDict(extra="forbid")

    systems: list[str] = Field(..., min_length=1, description="Registered system names the claim is about.")
    quote: str = Field(..., min_length=1, description="The paper's words.")

    _list = field_validator("systems", mode="before")(_names)


class DensityClaim(BaseModel):
    """The paper's claim that ``denser``'s map holds more points per metre of path than ``than``'s (Fig. 2c)."""

    model_config = ConfigDict(extra="forbid")

    denser: str = Field(..., description="Registered system name of the denser map.")
    than: str = Field(..., description="Registered system name it is compared with (each of its arms).")
    quote: str = Field(..., min_length=1, description="The paper's words.")


class FamilyClaim(BaseModel):
    """The families of methods (the paper's Sec. III-C) and its claim on feature-based against direct."""

    model_config = ConfigDict(extra="forbid")

    systems: dict[str, Literal["feature-based", "direct", "semi-direct"]] = Field(
        ..., description="Registered system name -> its family."
    )
    pair: tuple[SystemArm, SystemArm] | None = Field(
        None, description="The paper's own pair (feature-based first), compared beside the families."
    )
    quote: str = Field(..., min_length=1, description="The paper's words.")
