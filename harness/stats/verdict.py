"""The one verdict vocabulary: every word a comparison, a test's significance or a claim of the paper is judged
with, in the tables, the study and the files they write. A :class:`~enum.StrEnum`, so each member is written as
its value (``verdicts.csv``, ``study.json`` and ``findings.md`` read as they always have)."""

from __future__ import annotations

from enum import StrEnum


class Verdict(StrEnum):
    """A verdict word; the groups below are the places it is said."""

    # a claim of the paper against the data (the study)
    AGREES = "agrees"
    DIFFERS = "differs"
    CANNOT_TELL = "cannot tell"
    NOT_TESTABLE = "not testable here"  # a claim the data cannot contradict
    NO_TEST = "no test"  # a row that ran no test: never read as "not significant"
    NOT_APPLICABLE = "n/a"  # no claim to judge, or a p that is not finite
    # a test's Holm-adjusted p against alpha
    SIGNIFICANT = "significant"
    NOT_SIGNIFICANT = "not significant"
    # arm B against arm A on one metric: said only of a significant difference, its direction when the metric has one
    NOT_SHOWN = "not shown"
    B_BETTER = "B better"
    B_WORSE = "B worse"
    B_HIGHER = "B higher"
    B_LOWER = "B lower"
