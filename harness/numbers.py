"""The one number formatter of every table, page and document: a value with its significant digits (or decimals),
an interval, a p-value; a placeholder for a value that is missing (None, NaN or an infinity)."""

from __future__ import annotations

import math

#: The placeholder the pages and the report's tables write for a missing value.
DASH = "–"
#: The placeholder the study's tables and ``verdicts.csv`` write for a missing value.
NA = "n/a"


def number(
    v: float | None, digits: int = 4, *, missing: str = DASH, fixed: bool = False,
    small: tuple[float, int] | None = None, large: tuple[float, int] | None = None, nonfinite: bool = False,
) -> str:
    """``v`` with ``digits`` significant digits (``fixed``: ``digits`` decimals); ``missing`` for None, NaN or an
    infinity. ``small`` (below, digits): a value below ``below`` gets that many significant digits instead (so that
    fixed decimals do not write it as 0.0000); ``large`` (from, decimals): a value from ``from`` up gets that many
    decimals. ``nonfinite``: NaN and the infinities written as Python writes them (nan, inf), only None missing."""
    if v is None or not (nonfinite or math.isfinite(v)):
        return missing
    if large is not None and v >= large[0]:
        return f"{v:.{large[1]}f}"
    if small is not None and v < small[0]:
        return f"{v:.{small[1]}g}"
    return f"{v:.{digits}f}" if fixed else f"{v:.{digits}g}"


def number_or_na(v: float | None, digits: int = 3) -> str:
    """A value of the study's tables: :func:`number` with three significant digits, :data:`NA` when missing."""
    return number(v, digits, missing=NA)


def interval(low: float, high: float, digits: int = 3, *, missing: str = NA) -> str:
    """``[low, high]``, each end with :func:`number`; ``missing`` when either end is missing."""
    if not (math.isfinite(low) and math.isfinite(high)):
        return missing
    return f"[{number(low, digits)}, {number(high, digits)}]"


def p_value(p: float | None) -> str:
    """A p-value with four decimals, :data:`NA` when it is missing."""
    return number(p, 4, missing=NA, fixed=True)
