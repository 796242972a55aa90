"""The paper's orderings of the appearance statistics (Fig. 3 and 4, Sec. IV-B) checked on the study's datasets.

Each dataset plays the role of the paper's dataset it stands for, read from its catalog entry's ``environment``:
``forest`` (the synthetic trails and forest, standing for SFU Forest and the Hillwood UAV videos, and the real
forest videos), ``simulated`` (a game-engine forest: the calm forest, standing for the paper's Unreal forest, by
``study.analogues``) or ``classic`` (structured scenes: the synthetic street, and EuRoC MAV, TUM monoVO, KITTI,
TUM RGB-D, the Bebop office when prepared). A classic clip whose camera barely moves is not a reference
(:mod:`~harness.experiments.study.reference_motion`): it is left out with a note. An ordering "A above B" of one
statistic is checked on every pair of a dataset in role A and one in role B: the per-frame-pair values (the
paper's conventions: skip the first 30 frames, 10 fps) by the two-sided Mann-Whitney U test and a bootstrap 95 %
interval of the difference of the medians (:func:`harness.stats.pairtest.pair_test` with its effect
:data:`~harness.stats.pairtest.MEDIAN_DIFF`). Consecutive pairs
of one clip are correlated, so the p-values are optimistic; a pair agrees only when the test is significant and
the interval excludes zero.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.appearance.cache import cached_statistics
from harness.appearance.settings import AppearanceSettings
from harness.appearance.table import AppearanceTable
from harness.catalog.named import CATALOG, open_sequence
from harness.datasets.catalog_entry import STRUCTURED_ENVIRONMENTS
from harness.datasets.layouts import detect_format
from harness.datasets.sequence import Sequence as SequenceOfFrames
from harness.errors import HarnessError
from harness.experiments.config import StudyConfig
from harness.experiments.document import Section
from harness.experiments.study.claims import analogue_environment, paper_analogue, preset_analogue
from harness.experiments.study.common import (
    AGREES,
    CANNOT_TELL,
    DIFFERS,
    ClaimVerdict,
    dataset_name,
    no_test,
)
from harness.experiments.study.reference_motion import camera_step_m, check_reference
from harness.numbers import number_or_na
from harness.settings import names_a_path
from harness.stats.pairtest import MEDIAN_DIFF, pair_test
from harness.synth.embedded import read_generator_params

FOREST, SIMULATED, CLASSIC = "forest", "simulated", "classic"
#: Fewer finite values than this in either dataset: the pair cannot tell.
MIN_VALUES = 5


@dataclass(frozen=True)
class Ordering:
    """The paper's claim that ``statistic`` is higher in datasets of role ``higher`` than of role ``lower``."""

    figure: str
    statistic: str
    higher: str
    lower: str
    claim: str


_UNREAL_LOWEST = "the Unreal forest has the lowest median and the tightest distribution"
ORDERINGS: tuple[Ordering, ...] = (
    Ordering("Fig. 3a", "luminance_change", FOREST, CLASSIC, "median luminance change higher in the forest videos "
             "than in the classic ones (TUM)"),
    Ordering("Fig. 3a", "luminance_change", FOREST, SIMULATED, _UNREAL_LOWEST),
    Ordering("Fig. 3a", "luminance_change", CLASSIC, SIMULATED, _UNREAL_LOWEST),
    Ordering("Fig. 3b", "contrast_change", FOREST, CLASSIC, "median contrast change higher in the forest videos "
             "than in the classic ones (TUM)"),
    Ordering("Fig. 3b", "contrast_change", FOREST, SIMULATED, _UNREAL_LOWEST),
    Ordering("Fig. 3b", "contrast_change", CLASSIC, SIMULATED, _UNREAL_LOWEST),
    Ordering("Fig. 3c", "kl_divergence", FOREST, CLASSIC, "forest datasets less predictable frame to frame (higher "
             "KL divergence) than classic ones"),
    Ordering("Fig. 3c", "kl_divergence", FOREST, SIMULATED, "very low KL divergence in the Unreal data"),
    Ordering("Fig. 3d", "laplacian_var", FOREST, CLASSIC, "texture-heavy natural scenes at the high end of the "
             "variance of the Laplacian, indoor scenes at the other"),
    Ordering("Fig. 3d", "laplacian_var", FOREST, SIMULATED, "low variance of the Laplacian for the Unreal data"),
    Ordering("Fig. 4a", "sift_matches", CLASSIC, FOREST, "forest datasets achieve fewer median SIFT matches"),
    Ordering("Fig. 4b", "reprojected_mse", FOREST, SIMULATED, "the simulation has notably lower reprojected MSE"),
)


@dataclass(frozen=True)
class PairCheck:
    """One dataset of the higher role against one of the lower: medians, Mann-Whitney p, the interval of
    median(higher) - median(lower), and the verdict."""

    figure: str
    statistic: str
    higher: str
    lower: str
    n_higher: int
    n_lower: int
    median_higher: float
    median_lower: float
    p: float
    ci_low: float
    ci_high: float
    verdict: str
    why: str


@dataclass(frozen=True)
class OrderingCheck:
    ordering: Ordering
    pairs: list[PairCheck]
    verdict: str
    why: str


def environment_role(environment: str) -> str | None:
    """The role of a catalog environment: forest, simulated (a game-engine forest), classic (structured); None
    for a mixed one."""
    if environment == "forest":
        return FOREST
    if environment == "simulated_forest":
        return SIMULATED
    return CLASSIC if environment in STRUCTURED_ENVIRONMENTS else None


def analogue_role(analogue: str) -> str | None:
    """The role of the paper's dataset ``analogue`` (a ``study.analogues`` value): that of the environment its
    catalog entries state (:func:`~harness.experiments.study.claims.analogue_environment`); None when the catalog
    does not know it."""
    environment = analogue_environment(analogue)
    return None if environment is None else environment_role(environment)


def format_role(fmt: str) -> str | None:
    """The role of a dataset read by reader format ``fmt``: the role every catalog entry of that format shares,
    None when they differ (SFU's forest and road) or none has it."""
    roles = {environment_role(e.environment) for e in CATALOG.values() if e.format == fmt}
    return roles.pop() if len(roles) == 1 else None


def appearance_role(dataset: str, study: StudyConfig) -> str | None:
    """The role of ``dataset`` in the paper's comparison (module docstring): a synthetic forest by the paper's
    dataset its preset stands for in ``study.analogues`` (None without one), the synthetic street and every other
    catalog entry by its environment; a generated clip by its preset's analogue or its scene kind; another path by
    its reader format. None for one it has no place for."""
    analogue = paper_analogue(dataset, study)
    if analogue is not None:
        return analogue_role(analogue)
    name = dataset_name(dataset)
    if not names_a_path(dataset):
        entry = CATALOG.get(name.split(":")[0])
        if entry is None:
            return None
        role = environment_role(entry.environment)
        # a synthetic forest stands only for what study.analogues maps it to; a synthetic street is structured
        return role if not entry.generated or role == CLASSIC else None
    if Path(dataset).expanduser().exists():
        params = read_generator_params(Path(dataset).expanduser())
        if params is not None:  # a generated clip stands for what its preset stands for
            if params.scene.kind == "street":
                return CLASSIC
            stands_for = preset_analogue(params.preset, study)
            return None if stands_for is None else analogue_role(stands_for)
        try:
            return format_role(detect_format(Path(dataset)))
        except HarnessError:
            return None
    return None


def pair_verdict(higher: Sequence[float] | np.ndarray, lower: Sequence[float] | np.ndarray,
                 alpha: float = 0.05) -> tuple[ClaimVerdict, dict]:
    """Whether ``higher``'s values lie above ``lower``'s: agrees when Mann-Whitney p < alpha and the bootstrap 95 %
    interval of median(higher) - median(lower) is above zero, differs when significant with the interval below
    zero, cannot tell otherwise; no test with fewer than :data:`MIN_VALUES` finite values on a side."""
    a = [float(v) for v in higher if math.isfinite(v)]
    b = [float(v) for v in lower if math.isfinite(v)]
    test = pair_test(b, a, binary=False, metric="appearance", effect=MEDIAN_DIFF, arm_a="lower", arm_b="higher")
    numbers = {"n_higher": len(a), "n_lower": len(b), "median_higher": test.median_b,
               "median_lower": test.median_a, "p": test.p, "ci_low": test.ci_low, "ci_high": test.ci_high}
    if min(len(a), len(b)) < MIN_VALUES:
        return no_test(f"fewer than {MIN_VALUES} values ({len(a)}, {len(b)})"), numbers
    significant = math.isfinite(test.p) and test.p < alpha
    if significant and test.ci_low > 0:
        return ClaimVerdict(AGREES, f"higher, p = {test.p:.2g}"), numbers
    if significant and test.ci_high < 0:
        return ClaimVerdict(DIFFERS, f"lower, p = {test.p:.2g}"), numbers
    return ClaimVerdict(CANNOT_TELL, f"no clear difference (p = {test.p:.2g}, interval "
                                f"[{test.ci_low:.3g}, {test.ci_high:.3g}])"), numbers


def ordering_verdict(pairs: Sequence[PairCheck], ordering: Ordering, present: dict[str, list[str]]) -> ClaimVerdict:
    """All pairs agree: agrees; any pair differs: differs; otherwise cannot tell; no test with a role missing."""
    for role in (ordering.higher, ordering.lower):
        if not present.get(role):
            return no_test(f"no {role} dataset among those computed")
    verdicts = [p.verdict for p in pairs]
    if any(v == DIFFERS for v in verdicts):
        bad = [f"{p.higher} vs {p.lower}" for p in pairs if p.verdict == DIFFERS]
        return ClaimVerdict(DIFFERS, f"reversed for {', '.join(bad)}")
    if verdicts and all(v == AGREES for v in verdicts):
        return ClaimVerdict(AGREES, f"all {len(verdicts)} pair(s) in the paper's order")
    return ClaimVerdict(CANNOT_TELL, f"{verdicts.count(AGREES)} of {len(verdicts)} pair(s) in the paper's order, "
                                "the others not resolved")


def check_orderings(tables: dict[str, tuple[str, AppearanceTable]], alpha: float = 0.05) -> list[OrderingCheck]:
    """Every ordering of :data:`ORDERINGS` on ``tables`` (dataset name -> (role, its appearance table))."""
    present: dict[str, list[str]] = {}
    for name, (role, _) in tables.items():
        present.setdefault(role, []).append(name)
    out = []
    for o in ORDERINGS:
        pairs = []
        for hi in present.get(o.higher, []):
            for lo in present.get(o.lower, []):
                v, n = pair_verdict(tables[hi][1].values[o.statistic], tables[lo][1].values[o.statistic], alpha)
                pairs.append(PairCheck(o.figure, o.statistic, hi, lo, verdict=v.verdict, why=v.why, **n))
        v = ordering_verdict(pairs, o, present)
        out.append(OrderingCheck(o, pairs, v.verdict, v.why))
    return out


def appearance_tables(datasets: Sequence[str], notes: list[str], study: StudyConfig
                      ) -> dict[str, tuple[str, AppearanceTable]]:
    """The appearance table (paper conventions, through the cache) of each dataset that has a role; one that is
    not there, cannot be read or has no role is a note, and so is a classic one whose camera does not move as the
    forests' (:func:`~harness.experiments.study.reference_motion.check_reference`)."""
    settings = AppearanceSettings()
    opened: dict[str, tuple[str, SequenceOfFrames, float | None]] = {}
    for dataset in datasets:
        name = dataset_name(dataset)
        role = appearance_role(dataset, study)
        if names_a_path(dataset) and not Path(dataset).expanduser().exists():
            notes.append(f"appearance orderings: {name} left out: {dataset} is not there")
            continue
        if role is None:
            notes.append(f"appearance orderings: {name} left out: none of the paper's roles (forest, simulated, "
                         "classic) fits it")
            continue
        try:
            seq = open_sequence(dataset)
        except HarnessError as exc:
            notes.append(f"appearance orderings: {name} left out: {exc.message}")
            continue
        opened[name] = (role, seq, camera_step_m(seq, settings) if role in (FOREST, CLASSIC) else None)
    forest_steps = [step for role, _, step in opened.values() if role == FOREST and step is not None]
    out: dict[str, tuple[str, AppearanceTable]] = {}
    for name, (role, seq, step) in opened.items():
        if role == CLASSIC:
            motion = check_reference(name, step, forest_steps)
            if not motion.moving:
                notes.append(motion.note)
                continue
        try:
            out[name] = (role, cached_statistics(seq, settings))
        except HarnessError as exc:
            notes.append(f"appearance orderings: {name} left out: {exc.message}")
    return out


def ordering_section(checks: list[OrderingCheck], tables: dict[str, tuple[str, AppearanceTable]]) -> Section:
    sec = Section("Study: the paper's appearance orderings (Fig. 3 and 4)")
    roles = ", ".join(f"{n} ({r})" for n, (r, _) in tables.items()) or "none"
    sec.para("Each ordering of the paper checked on every pair of datasets in the two roles (" + roles + "): "
             "median per frame pair (skip 30 frames, 10 fps), two-sided Mann-Whitney U test and a bootstrap 95 % "
             "interval of the difference of the medians; a pair is in the paper's order when the test is "
             "significant and the interval excludes zero (frame pairs of one clip are correlated, so the p-values "
             "are optimistic). An ordering agrees when every pair is in order, differs when one pair is reversed. "
             "A classic clip whose camera moves less than a quarter of the forests' step between the frames "
             "compared (or has no ground truth to show it moves) is no reference and is left out with a note: "
             "it would meet the forest-above-classic orderings by standing still.")
    header = ["figure", "statistic", "paper", "higher (median)", "lower (median)", "pairs in order", "verdict"]
    body = []
    for c in checks:
        hi = sorted({(p.higher, p.median_higher) for p in c.pairs})
        lo = sorted({(p.lower, p.median_lower) for p in c.pairs})
        body.append([
            c.ordering.figure, c.ordering.statistic, c.ordering.claim,
            f"{c.ordering.higher}: " + (", ".join(f"{n} {number_or_na(m)}" for n, m in hi) or "none"),
            f"{c.ordering.lower}: " + (", ".join(f"{n} {number_or_na(m)}" for n, m in lo) or "none"),
            f"{sum(p.verdict == AGREES for p in c.pairs)}/{len(c.pairs)}", f"{c.verdict}: {c.why}",
        ])
    sec.add_table(header, body)
    medians = {n: float(np.nanmedian(t.values["reprojected_mse"])) if np.isfinite(t.values["reprojected_mse"]).any()
               else math.nan for n, (_, t) in tables.items()}
    if medians:
        sec.para("Median reprojected MSE per dataset (frame-to-frame overlap, Fig. 4b): "
                 + ", ".join(f"{n} {number_or_na(m)}" for n, m in medians.items()) + ".")
    return sec
