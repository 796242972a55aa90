"""The one status of a run, from how the process ended and what it wrote (first matching rule wins).

1. ``oom``: the backend killed the process for exceeding the memory limit, or it died of an allocation failure.
2. ``timeout``: the wall-clock limit was reached and the process group killed.
3. ``crashed``: killed by a signal, or a non-zero exit code.
4. ``bad_output``: exit 0 but the driver output is missing or malformed, or it reports fewer frames than fed, or
   timestamps that were not fed.
5. ``not_initialised``: no frame was tracked.
6. ``lost``: the tracked fraction is below the run's threshold.
7. ``ok``.
"""

from __future__ import annotations

from harness.run.contract import ExecOutcome, RunStatus


def classify(
    outcome: ExecOutcome,
    bad_output: str | None,
    n_tracked: int,
    n_frames: int,
    lost_below: float,
) -> tuple[RunStatus, str | None]:
    """(status, reason) for a finished run; ``bad_output`` is the reason the output could not be read, if any."""
    if outcome.oom:
        return RunStatus.oom, "memory limit exceeded"
    if outcome.timed_out:
        return RunStatus.timeout, f"wall-clock limit reached after {outcome.wall_s:.1f} s"
    if outcome.signal is not None:
        return RunStatus.crashed, f"killed by signal {outcome.signal}"
    if outcome.exit_code not in (0, None):
        return RunStatus.crashed, f"exit code {outcome.exit_code}"
    if bad_output is not None:
        return RunStatus.bad_output, bad_output
    if n_tracked == 0:
        return RunStatus.not_initialised, "no frame was tracked"
    fraction = n_tracked / n_frames if n_frames else 0.0
    if fraction < lost_below:
        return RunStatus.lost, f"tracked {fraction:.1%} of frames, below the {lost_below:.0%} threshold"
    return RunStatus.ok, None
