"""The one number formatter: significant digits or decimals, intervals, p-values, and the placeholders."""

from __future__ import annotations

import math

from harness.experiments.document import fmt
from harness.numbers import DASH, NA, interval, number, number_or_na, p_value


def test_number_digits_and_placeholders() -> None:
    assert number(0.123456) == "0.1235" and number(0.123456, 2) == "0.12" and number(1234567.0) == "1.235e+06"
    assert number(0.5, 3, fixed=True) == "0.500"
    assert number(None) == number(math.nan) == number(math.inf) == DASH
    assert number(-math.inf, missing=NA) == NA


def test_small_and_large_values_and_python_placeholders() -> None:
    """The options the synthetic-realism and appearance tables need to write what they always wrote."""
    assert number(0.0123456, fixed=True, small=(1e-3, 2)) == "0.0123"
    assert number(0.00012345, fixed=True, small=(1e-3, 2)) == "0.00012"
    assert number(123.4, fixed=True, small=(1e-3, 2), large=(10.0, 0)) == "123"
    assert number(9.5, fixed=True, small=(1e-3, 2), large=(10.0, 0)) == "9.5000"
    assert number(math.nan, nonfinite=True) == "nan" and number(-math.inf, 4, fixed=True, nonfinite=True) == "-inf"
    assert number(None, missing="", nonfinite=True) == ""


def test_interval_and_p_value() -> None:
    assert interval(0.12345, 1.5) == "[0.123, 1.5]" and interval(0.12345, 1.5, 2) == "[0.12, 1.5]"
    assert interval(math.nan, 1.0) == interval(0.0, math.inf) == NA
    assert p_value(2 / 1024) == "0.0020" and p_value(None) == p_value(math.nan) == NA


def test_the_pages_and_the_study_use_it() -> None:
    assert fmt is number
    assert number_or_na(0.98765) == "0.988" and number_or_na(math.nan) == NA and number_or_na(0.5, 2) == "0.5"
    assert interval(0.01, 0.2) == "[0.01, 0.2]" and interval(math.nan, 1.0) == NA
