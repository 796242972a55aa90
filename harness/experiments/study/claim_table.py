"""The experiment's claims as one table: each with the paper's words, the test that decides it, the outcome that
would contradict it and when the data cannot (the rules of :mod:`harness.experiments.study.testable`). Shown in
the study's findings and written to a file the docs quote (:func:`claims_markdown`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from harness.experiments.config import StudyConfig
from harness.experiments.document import Section
from harness.experiments.paper_claims import ClaimTest, Falsifiable
from harness.experiments.study import clouds, loops, no_difference
from harness.experiments.study.claims import CLAIM_RATE, contradiction, min_scenes
from harness.experiments.study.testable import loop_reason

TITLE = "Study: the paper's claims and what would contradict them"
TESTS = {
    ClaimTest.OK_RATE: f"ok_rate: exact 95 % Clopper-Pearson interval of the share of scenes against {CLAIM_RATE:g} "
    f"(at least {min_scenes()} scenes)",
    ClaimTest.PAIRED: "paired: exact Wilcoxon signed-rank test over scenes",
    ClaimTest.EQUIVALENCE: "equivalence: the paired intervals over scenes inside the margin",
    ClaimTest.THRESHOLD: "threshold: the value's 95 % interval against the stated threshold",
    ClaimTest.OUTPUT: "output: the system's own messages in its runs' output",
}


@dataclass(frozen=True)
class ClaimRow:
    """One claim: what it is about, the paper's words, its test, what would contradict it, when it is not
    testable."""

    kind: str
    about: str
    quote: str
    test: str
    contradicted_by: str
    not_testable_when: str


def _when(claim: Falsifiable, extra: list[str] | None = None) -> str:
    parts = list(extra or [])
    if claim.window_s is not None:
        parts.append(f"clips shorter than {claim.window_s:g} s")
    parts += [f"scenes without {n.replace('_', ' ')}" for n in claim.needs]
    return "; ".join(parts) or "-"


def claim_rows(study: StudyConfig) -> list[ClaimRow]:
    """Every claim of ``study`` with an outcome, in the order the experiment states them."""
    rows = []
    for c in study.claims:
        if c.outcome is None:
            continue
        where = ", ".join(c.analogue) or "any dataset"
        bounds = ", ".join(f"{k} {'below ' + format(b.below, 'g') if b.below is not None else ''}"
                           f"{'at least ' + format(b.at_least, 'g') if b.at_least is not None else ''}".strip()
                           for k, b in c.params.items())
        about = f"{', '.join(c.system)}{' (' + bounds + ')' if bounds else ''} on {where}: {c.outcome}"
        rows.append(ClaimRow("tracking", about, c.quote, TESTS[c.test], c.contradicted_by or contradiction(c.outcome),
                             _when(c)))
    for leg in study.return_leg:
        rows.append(ClaimRow("return leg", f"{leg.system}: ratio below {leg.ratio_below:g} ({leg.reading})",
                             leg.quote, TESTS[leg.test], leg.contradicted_by or "the ratio's interval at or above "
                             "the threshold", _when(leg)))
    if study.loop_closure is not None:
        lc = study.loop_closure
        odometry = [f"{s}: no loop closure" for s in lc.systems if loop_reason(s) is not None]
        rows.append(ClaimRow("loop closure", ", ".join(lc.systems), lc.quote, TESTS[lc.test or ClaimTest.OUTPUT],
                             lc.contradicted_by or loops.CONTRADICTED_BY, _when(lc, odometry)))
    if study.density is not None:
        d = study.density
        rows.append(ClaimRow("density", f"{d.denser} denser than {d.than}", d.quote, TESTS[d.test],
                             d.contradicted_by or clouds.DENSITY_CONTRADICTED_BY, _when(d)))
    if study.ground is not None:
        g = study.ground
        rows.append(ClaimRow("the ground", ", ".join(g.systems), g.quote, TESTS[g.test or ClaimTest.PAIRED],
                             g.contradicted_by or clouds.GROUND_CONTRADICTED_BY, _when(g)))
    if study.families is not None:
        f = study.families
        rows.append(ClaimRow("families", f"feature-based vs direct, no difference within +-{f.margin:g}", f.quote,
                             TESTS[f.test], f.contradicted_by or no_difference.CONTRADICTED_BY, _when(f)))
    return rows


def claims_section(study: StudyConfig) -> Section:
    """The claims table with a paragraph on the not-testable rules."""
    sec = Section(TITLE)
    sec.para("Each claim of the experiment (study: block), judged over the scenes of a family (the replicate is a "
             "scene). Not testable here, by rule: a loop-closure claim of a system without loop closure (a visual "
             "odometry cannot close a loop, so the claim cannot come out any other way); a claim about a duration "
             "on clips shorter than it; a claim needing ground truth or GPS on scenes without it.")
    sec.add_table(["claim", "about", "the paper", "test", "contradicted by", "not testable on"],
                  [[r.kind, r.about, r.quote, r.test, r.contradicted_by, r.not_testable_when]
                   for r in claim_rows(study)])
    return sec


def claims_markdown(study: StudyConfig) -> str:
    """:func:`claims_section` as markdown (what ``experiments/paper_claims.md`` holds for paper.yaml)."""
    return "".join(block + "\n\n" for block in claims_section(study).md)


def write_claims(experiment: Path, out: Path) -> Path:
    """Write :func:`claims_markdown` of the experiment file ``experiment`` to ``out``."""
    from harness.experiments.config import load_experiment

    out.write_text(claims_markdown(load_experiment(experiment).study or StudyConfig()), encoding="utf-8")
    return out
