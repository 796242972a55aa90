"""The nightly verdict of an arm over its scenes: each scene is judged against its own baseline band
(:func:`harness.experiments.nightly.run.check_arms`), and the arm regressed when a strict majority of the scenes it
was compared on is out of band on the bad side.

The rule, for n compared scenes of one (arm, metric) (a scene absent from the baseline is ``new`` and not counted):

    bad  = scenes regressed or missing,   good = scenes improved,   need = n // 2 + 1  (a strict majority)
    verdict = missing   if the missing scenes alone reach need
              regressed if bad >= need
              improved  if good >= need
              pass      otherwise (scenes out of band are shown, with their count, but are no verdict)

With one scene (an arm on a single dataset, as before scene families) that is the scene's own verdict; with 2 or
more scenes need >= 2, so a single noisy scene never makes a regression. Why a majority of per-scene bands rather
than a sign test over scenes: each scene's band already holds that scene's run-to-run spread, so a scene out of
band is rare under no change (probability p, a few percent at k = 3 with the floors); the chance that a strict
majority is out of band by chance is the binomial tail P(X >= need | n, p), at p = 0.05 0.7 % for 3 scenes and
0.1 % for 5, while a change that shows on most scenes is caught. An exact sign test of the paired change over the
scenes cannot say anything below 6 scenes at the 5 % level (its smallest two-sided p for 5 scenes is 2/32), and the
nightly runs 3 to 5 scenes a preset to stay cheap.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from harness.experiments.nightly.baselines import BandCheck

PASS, REGRESSED, IMPROVED, NEW, MISSING = "pass", "regressed", "improved", "new", "missing"
#: The verdicts that fail the nightly (exit code 1).
FAILING = (REGRESSED, MISSING)


@dataclass(frozen=True)
class ArmVerdict:
    """The verdict of one (arm, metric) on a night over the scenes it was compared on (see the module docstring)."""

    arm_id: str
    metric: str
    direction: str
    n_scenes: int  # scenes compared with their baseline (not new)
    n_regressed: int  # out of band on the bad side
    n_missing: int  # measured by the baseline, not tonight
    n_improved: int  # out of band on the good side
    verdict: str

    @property
    def n_bad(self) -> int:
        return self.n_regressed + self.n_missing

    @property
    def needed(self) -> int:
        """Scenes out of band on one side that make a verdict: a strict majority of the compared scenes."""
        return majority(self.n_scenes)

    def summary(self) -> str:
        """``2 of 5 scenes out of band (bad side), 1 improved`` (the counts behind the verdict)."""
        if self.verdict == NEW:
            return "not in the baseline"
        text = f"{self.n_bad} of {self.n_scenes} scene{'s' if self.n_scenes != 1 else ''} worse"
        if self.n_missing:
            text += f" ({self.n_missing} missing)"
        return text + (f", {self.n_improved} better" if self.n_improved else "")


def majority(n: int) -> int:
    """The smallest strict majority of ``n`` scenes (1 of 1, 2 of 2 or 3, 3 of 4 or 5)."""
    return n // 2 + 1


def scene_verdict(n_scenes: int, n_regressed: int, n_missing: int, n_improved: int) -> str:
    """The verdict over scenes from the counts of scenes out of band (the rule of the module docstring)."""
    if n_scenes == 0:
        return NEW
    need = majority(n_scenes)
    if n_missing >= need:
        return MISSING
    if n_regressed + n_missing >= need:
        return REGRESSED
    if n_improved >= need:
        return IMPROVED
    return PASS


def arm_verdicts(checks: Iterable[BandCheck]) -> list[ArmVerdict]:
    """One verdict per (arm, metric) of ``checks`` (per-scene band checks), in the order they first appear; an arm
    whose every scene is new gets one ``new`` verdict with metric ``*``."""
    groups: dict[tuple[str, str], list[BandCheck]] = {}
    for c in checks:
        groups.setdefault((c.arm_id, c.metric), []).append(c)
    out = []
    for (arm_id, metric), group in groups.items():
        compared = [c for c in group if c.verdict != NEW]
        n_reg, n_miss, n_imp = (sum(1 for c in compared if c.verdict == v) for v in (REGRESSED, MISSING, IMPROVED))
        direction = next((c.direction for c in compared if c.direction), "")
        verdict = scene_verdict(len(compared), n_reg, n_miss, n_imp)
        out.append(ArmVerdict(arm_id, metric, direction, len(compared), n_reg, n_miss, n_imp, verdict))
    return out
