"""The one number formatter of every table, page and document: a value with its significant digits (or decimals),
an interval, a p-value; a placeholder for a value that is missing (None, NaN or an infinity)."""

from __future__ import annotations

import math

#: The placeholder the pages and the report's tables write for a missing value.
DASH = "–"
#: The placeholder the study's tables and ``verdicts.csv`` write for a missing value.
NA = "n/a"


def number(v: float | None, digits: int = 4, *, missing: str = DASH, fixed: bool = False) -> str:
    """``v`` with ``digits`` significant digits (``fixed``: ``digits`` decimals); ``missing`` for None, NaN or an
    infinity."""
    if v is None or not math.isfinite(v):
        return missing
    return f"{v:.{digits}f}" if fixed else f"{v:.{digits}g}"


def interval(low: float, high: float, digits: int = 3, *, missing: str = NA) -> str:
    """``[low, high]``, each end with :func:`number`; ``missing`` when either end is missing."""
    if not (math.isfinite(low) and math.isfinite(high)):
        return missing
    return f"[{number(low, digits)}, {number(high, digits)}]"


def p_value(p: float | None) -> str:
    """A p-value with four decimals, :data:`NA` when it is missing."""
    return number(p, 4, missing=NA, fixed=True)
