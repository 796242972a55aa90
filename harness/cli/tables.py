"""The CLI's tables: one style, one width rule, and key columns that are never cut.

A table is printed at the terminal's width, or at :data:`PIPE_WIDTH` columns when the output is a pipe or a file
(``COLUMNS`` overrides both). Each :class:`Col` is a key (always shown whole: an id, a name, a status), shrinkable
(cut with an ellipsis when space is short, down to its header's width) or neither (shown whole or hidden). When
the table does not fit, the shrinkable columns are cut first, then the non-key columns are hidden from the right,
and a note names the hidden ones. If the key columns alone are wider than the output, the table is printed wider
than the output rather than cutting them.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from rich.console import Console
    from rich.table import Table

PIPE_WIDTH = 100


@dataclass(frozen=True)
class Col:
    """One column: ``header``; ``key`` never cut nor hidden; ``shrink`` may end in an ellipsis, down to
    ``min_width`` (default: the header's width); ``max_width`` the widest its cells are shown (characters, a
    longer cell ends in an ellipsis; not for key columns)."""

    header: str
    key: bool = False
    justify: Literal["left", "right"] = "left"
    shrink: bool = False
    min_width: int | None = None
    max_width: int | None = None


def table_console(pipe_width: int = PIPE_WIDTH) -> Console:
    """The console tables print on: the terminal's width, ``pipe_width`` columns into a pipe or file, or
    ``COLUMNS`` when set."""
    from rich.console import Console

    return Console(width=None if sys.stdout.isatty() or os.environ.get("COLUMNS") else pipe_width)


def _overhead(n_columns: int) -> int:
    """Characters a table of :func:`_table` style adds around ``n_columns`` cells: an edge space each side, one
    padding space each side of every cell but the outer ones, one separator space between cells."""
    return 3 * n_columns - 1 if n_columns else 0


def _table(cols: Sequence[Col], widths: Sequence[int], title: str | None) -> Table:
    from rich import box
    from rich.table import Table

    table = Table(title=title, box=box.SIMPLE_HEAD, title_justify="left", pad_edge=False)
    for col, width in zip(cols, widths):
        table.add_column(col.header, justify=col.justify, no_wrap=True, overflow="ellipsis",
                         min_width=width, max_width=width)  # fmt: skip
    return table


def fit_widths(cols: Sequence[Col], rows: Sequence[Sequence[str]], width: int) -> tuple[list[int], list[int]]:
    """The columns shown (indices into ``cols``) and their content widths (characters) for an output ``width``
    columns wide; ``rows`` hold rich markup. See the module docstring for the rule."""
    from rich.text import Text

    natural = []
    for i, col in enumerate(cols):
        cells = [Text.from_markup(row[i]).cell_len for row in rows] + [len(col.header)]
        natural.append(min(max(cells), col.max_width) if col.max_width and not col.key else max(cells))
    floor = [min(n, max(len(c.header), c.min_width or 0)) if c.shrink and not c.key else n
             for c, n in zip(cols, natural)]  # fmt: skip
    shown = list(range(len(cols)))
    while sum(floor[i] for i in shown) + _overhead(len(shown)) > width:
        hideable = [i for i in shown if not cols[i].key]
        if not hideable:
            break
        shown.remove(hideable[-1])
    widths = {i: natural[i] for i in shown}
    excess = sum(widths.values()) + _overhead(len(shown)) - width
    while excess > 0:  # cut the widest shrinkable column by one character at a time
        cuttable = [i for i in shown if widths[i] > floor[i]]
        if not cuttable:
            break
        widest = max(cuttable, key=lambda i: widths[i])
        widths[widest] -= 1
        excess -= 1
    return shown, [widths[i] for i in shown]


def print_table(console: Console, cols: Sequence[Col], rows: Sequence[Sequence[str]],
                title: str | None = None) -> list[str]:  # fmt: skip
    """Print ``rows`` (rich markup cells, one per column of ``cols``) fitted to ``console``'s width; the headers of
    the columns hidden to fit (also named in a dim note under the table)."""
    shown, widths = fit_widths(cols, rows, console.width)
    table = _table([cols[i] for i in shown], widths, title)
    for row in rows:
        table.add_row(*(row[i] for i in shown))
    needed = sum(widths) + _overhead(len(widths))
    if needed > console.width:  # the key columns alone are wider: print them whole, let the lines run on
        table.width = needed
    console.print(table, crop=False)
    hidden = [cols[i].header for i in range(len(cols)) if i not in shown]
    if hidden:
        console.print(f"[dim]hidden to fit {console.width} columns: {', '.join(hidden)}[/dim]", highlight=False)
    return hidden
