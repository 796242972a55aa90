"""A claim of "no difference" (the paper's "no specific advantage ... feature-based vs. direct", "the paper's pair
agrees") judged by equivalence, never by a p above alpha: a p above alpha is what too few scenes give whatever
the truth, so it cannot contradict anything.

The rule (test ``equivalence``) on the comparisons of the claim (:class:`harness.stats.pairtest.PairTest`,
paired by scene: the ok rate and the tracked fraction, each a difference B - A on 0..1):

- **agrees** when every comparison is equivalent within +-margin: its 95 % interval lies inside the margin
  (:func:`harness.stats.pairtest.equivalent`);
- **differs** when a comparison shows a difference larger than the margin: significant (Holm-adjusted p below
  alpha) with its effect beyond the margin;
- **cannot tell** otherwise (an interval reaches past the margin: the data are too few to show equivalence);
- **no test** when a comparison has no interval (no scene with both arms).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from harness.experiments.study.common import AGREES, CANNOT_TELL, DIFFERS, ClaimVerdict, no_test
from harness.numbers import interval
from harness.stats.pairtest import PairTest, equivalent

#: What contradicts a "no difference" claim unless the experiment states it.
CONTRADICTED_BY = "a difference beyond the margin, significant over scenes"


def _describe(test: PairTest) -> str:
    n = f"{test.n_pairs} scene(s)" if test.n_pairs else f"{test.n_a} vs {test.n_b} run(s)"
    return f"{test.metric} {test.effect:+.3g} {interval(test.ci_low, test.ci_high)} over {n}"


def no_difference_verdict(tests: Sequence[PairTest], margin: float | Mapping[str, float], alpha: float = 0.05
                          ) -> ClaimVerdict:
    """The module docstring's rule on ``tests`` (the claim's comparisons of B against A) with +-``margin`` (one
    for every metric, or metric -> margin; a metric without one cannot be shown equivalent)."""
    if not tests:
        return no_test("no comparison of the two sides")

    def width(t: PairTest) -> float:
        return margin if isinstance(margin, (int, float)) else margin.get(t.metric, math.nan)

    lacking = [t.metric for t in tests if equivalent(t, width(t)) is None]
    if lacking:
        return no_test(f"no interval for {', '.join(lacking)} (no scene with both sides)")
    text = "; ".join(_describe(t) for t in tests)
    beyond = [t for t in tests if math.isfinite(t.p_holm) and t.p_holm < alpha and not abs(t.effect) <= width(t)]
    if beyond:
        return ClaimVerdict(DIFFERS, f"{beyond[0].metric} differs beyond +-{width(beyond[0]):g}, significant "
                            f"after Holm (p = {beyond[0].p_holm:.2g}): {text}")
    if all(equivalent(t, width(t)) for t in tests):
        return ClaimVerdict(AGREES, f"every interval inside its margin: {text}")
    floors = [t.floor for t in tests if math.isfinite(t.floor)]
    low = f"; the smallest attainable p is {min(floors):.2g}" if floors else ""
    return ClaimVerdict(CANNOT_TELL,
                        f"an interval reaches beyond its margin, too wide to show no difference{low}: {text}")
