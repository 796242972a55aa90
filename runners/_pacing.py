"""How frames are fed to a system: the ``pacing`` parameters every SLAM runner shares.

``lockstep`` (the default) hands the next frame to the system only when it has finished with the previous one,
back end included; each driver says what that means for its system (ORB-SLAM2: local mapping has taken the
keyframe queue and is idle; DSO: its sequential mode; LSD-SLAM: mapping and constraint-search queues drained; SVO:
its depth filter run synchronously; ORB-SLAM3: every thread of the system idle, :mod:`runners._idle`). A run's
outcome then does not depend on the machine's speed or load. ``realtime`` plays the frames at ``playback_speed``
times their timestamps, as the systems' own examples do, plus ``idle_ratio`` times each frame's processing time:
on a slow or busy machine such a run measures the machine as much as the system.
"""

from __future__ import annotations

from enum import Enum
from typing import Any

from pydantic import BaseModel, Field, model_validator

from harness.formats.driver_args import ArgValue, key_value_args


class RealtimeOnlyError(ValueError):
    """A realtime-only field set under lockstep pacing (raised inside pydantic validation; ``field`` names it)."""

    def __init__(self, name: str) -> None:
        self.field = name
        super().__init__(f"{name} applies to pacing: realtime only (lockstep feeds each frame when the system is "
                         f"done with the last); set pacing: realtime, or leave {name} at its default")


class Pacing(str, Enum):
    lockstep = "lockstep"
    realtime = "realtime"


class PacingParams(BaseModel):
    """The pacing fields of a runner's parameters (mixed into its ``Params``)."""

    pacing: Pacing = Field(
        Pacing.lockstep,
        description="lockstep: the next frame only when the system (back end included) has finished the previous "
        "one, so results do not depend on the machine; realtime: frames at playback_speed x their timestamps, as "
        "the systems' own examples play them.",
    )
    playback_speed: float = Field(
        1.0, ge=0, le=100,
        description="realtime only: multiple of the real frame rate (1 = real time; 0 = as fast as tracking returns).",
    )
    idle_ratio: float = Field(
        0.0, ge=0, le=20,
        description="realtime only: after each frame also wait at least this multiple of its processing time.",
    )

    @model_validator(mode="after")
    def _realtime_only(self) -> PacingParams:
        if self.pacing is Pacing.lockstep:
            for name in ("playback_speed", "idle_ratio"):
                if getattr(self, name) != type(self).model_fields[name].default:
                    raise RealtimeOnlyError(name)
        return self

    def pacing_options(self) -> dict[str, ArgValue]:
        """The C++ drivers' pacing options by key (``pacing``, and ``speed`` and ``idle_ratio`` when realtime)."""
        if self.pacing is Pacing.lockstep:
            return {"pacing": "lockstep"}
        return {"pacing": "realtime", "speed": self.playback_speed, "idle_ratio": self.idle_ratio}

    def pacing_args(self) -> list[str]:
        """The pacing options as the C++ drivers' ``key=value`` words."""
        return key_value_args(self.pacing_options())

    def pacing_record(self) -> dict[str, Any]:
        """What a run records of its pacing (``metrics.json`` ``pacing``)."""
        out: dict[str, Any] = {"mode": self.pacing.value}
        if self.pacing is Pacing.realtime:
            out.update(playback_speed=self.playback_speed, idle_ratio=self.idle_ratio)
        return out


class PacedRunnerMixin:
    """For runners whose parameters are :class:`PacingParams`: the run records their pacing."""

    def pacing(self, params: PacingParams) -> dict[str, Any] | None:
        return params.pacing_record()
