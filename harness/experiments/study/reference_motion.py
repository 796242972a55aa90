"""A clip that does not move is never a classic reference: the camera's motion between the frames the appearance
statistics compare, from the sequence's ground truth, against the forests'.

Frame-to-frame change statistics (reprojected MSE, luminance and contrast change, KL divergence) grow with the
camera's step between the two frames; a classic clip whose camera barely moves is "below the forest" on every one
of them whatever its scene. The step of a sequence is the median translation (m) of its ground truth between
consecutive frames the statistics see (:func:`harness.appearance.settings.kept_frames`: the paper's skip of 30
frames, 10 fps), positions interpolated at the frame times; a sequence without ground truth over its frames has
no known step and is refused as a reference. A reference is kept when its step is at least
:data:`MIN_STEP_FRACTION` of the median step of the forest sequences it is compared with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.appearance.settings import AppearanceSettings, kept_frames
from harness.datasets.sequence import Sequence
from harness.errors import HarnessError

#: A reference whose step is below this fraction of the forests' median step does not move as they do.
MIN_STEP_FRACTION = 0.25


def camera_step_m(seq: Sequence, settings: AppearanceSettings | None = None) -> float | None:
    """Median camera translation (m) between consecutive frames the statistics see; None without ground truth
    covering at least two of them."""
    gt = seq.ground_truth
    if gt is None or len(gt.timestamps_s) < 2:
        return None
    try:
        times = np.asarray(kept_frames(seq, settings or AppearanceSettings()).timestamps_s, float)
    except HarnessError:
        return None
    t_gt = np.asarray(gt.timestamps_s, float)
    times = times[(times >= t_gt[0]) & (times <= t_gt[-1])]
    if len(times) < 2:
        return None
    pos = np.stack([np.interp(times, t_gt, gt.positions[:, k]) for k in range(3)], axis=1)
    return float(np.median(np.linalg.norm(np.diff(pos, axis=0), axis=1)))


@dataclass(frozen=True)
class MotionCheck:
    """Whether a reference moves as the forests do: its step, the forests' median step (m; NaN when unknown), and
    the note for the report when it does not."""

    moving: bool
    step_m: float | None
    forest_step_m: float
    note: str


def check_reference(name: str, step_m: float | None, forest_steps_m: list[float]) -> MotionCheck:
    """The rule of the module docstring for reference ``name`` with step ``step_m`` against the forests' steps."""
    known = [s for s in forest_steps_m if s is not None and math.isfinite(s)]
    forest = float(np.median(known)) if known else math.nan
    if step_m is None:
        return MotionCheck(False, None, forest, f"appearance orderings: {name} left out as a classic reference: "
                           "no ground truth over its frames, so its camera cannot be shown to move")
    if step_m <= 0 or (known and step_m < MIN_STEP_FRACTION * forest):
        return MotionCheck(False, step_m, forest, f"appearance orderings: {name} left out as a classic reference: "
                           f"its camera moves {step_m * 100:.2g} cm between the frames compared (median), under "
                           f"{MIN_STEP_FRACTION:g} of the forests' {forest * 100:.2g} cm" + (
                               "" if known else " (no forest step known)") + ", so its lower change "
                           "would come from standing still, not from the scene")
    return MotionCheck(True, step_m, forest, "")
