"""The one status of a run, from how the process ended and what it wrote (first matching rule wins).

1. ``oom``: the backend killed the process for exceeding the memory limit, or it died of an allocation failure.
2. ``timeout``: the wall-clock limit was reached and the process group killed.
3. ``crashed``: killed by a signal, or a non-zero exit code.
4. ``bad_output``: exit 0 but the driver output is missing or malformed, or it reports fewer frames than fed, or
   timestamps that were not fed.
5. ``not_initialised``: no frame was tracked.
6. ``late_init`` / ``lost``: the tracked fraction is below the run's threshold. ``late_init`` when tracking never
   stopped once it began (no loss, no new map: every frame from the first tracked one to the last fed one has a
   pose, :attr:`harness.traj.tracking.TrackingStats.n_losses` = 0), so the shortfall is all before initialisation;
   ``lost`` when tracking stopped at least once (a gap, a reset into a new map, or untracked frames at the end).
   Neither is a success: both are outcomes of the system, counted as not ``ok`` by studies and sweeps alike.
7. ``diverged``: where ground truth or GPS can judge it, fewer than half of the tracked frames are correct (their
   aligned position error is within the bound of :mod:`harness.traj.correct`): the system claims frames it has
   wrong.
8. ``ok``.
"""

from __future__ import annotations

from harness.run.contract import ExecOutcome, RunStatus
from harness.traj.correct import DIVERGED_BELOW


def classify(
    outcome: ExecOutcome,
    bad_output: str | None,
    n_tracked: int,
    n_frames: int,
    lost_below: float,
    correct_of_tracked: float | None = None,
    timeout_s: float | None = None,
    n_losses: int | None = None,
) -> tuple[RunStatus, str | None]:
    """(status, reason) for a finished run; ``bad_output`` is the reason the output could not be read, if any;
    ``correct_of_tracked`` the share of tracked frames that are correct (None: no reference to judge them);
    ``timeout_s`` the wall-clock limit the run had (its reason names the limit and, apart, when the stopped system
    ended: stopping takes a grace period beyond the limit); ``n_losses`` the times tracking stopped
    (:func:`harness.traj.tracking.tracking_stats`; None: unknown, read as ``lost``)."""
    if outcome.oom:
        return RunStatus.oom, "memory limit exceeded"
    if outcome.timed_out:
        if timeout_s is None:
            return RunStatus.timeout, f"wall-clock limit reached; the system was stopped at {outcome.wall_s:.1f} s"
        stopping = max(0.0, outcome.wall_s - timeout_s)
        return RunStatus.timeout, (f"wall-clock limit of {timeout_s:g} s reached; stopping the system took "
                                   f"{stopping:.1f} s more (it ended at {outcome.wall_s:.1f} s)")
    if outcome.signal is not None:
        return RunStatus.crashed, f"killed by signal {outcome.signal}"
    if outcome.exit_code not in (0, None):
        return RunStatus.crashed, f"exit code {outcome.exit_code}"
    if bad_output is not None:
        return RunStatus.bad_output, bad_output
    if n_tracked == 0:
        return RunStatus.not_initialised, "no frame was tracked"
    fraction = n_tracked / n_frames if n_frames else 0.0
    if fraction < lost_below and n_losses == 0:
        first = n_frames - n_tracked  # no loss: the tracked frames are the last n_tracked ones
        return RunStatus.late_init, (f"initialised late, at frame {first} of {n_frames}, then tracked every frame to "
                                     f"the end: {fraction:.1%} of frames, below the {lost_below:.0%} threshold")
    if fraction < lost_below:
        return RunStatus.lost, f"tracked {fraction:.1%} of frames, below the {lost_below:.0%} threshold"
    if correct_of_tracked is not None and correct_of_tracked < DIVERGED_BELOW:
        return RunStatus.diverged, (f"only {correct_of_tracked:.1%} of the tracked frames are within the correctness "
                                    f"bound of the reference (fewer than {DIVERGED_BELOW:.0%})")
    return RunStatus.ok, None
