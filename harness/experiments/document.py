"""Building blocks of the generated documents (the sweep report, its study section, the failure map): a section
kept as markdown and HTML side by side, tables, figures, number formatting, the page around the sections, and the
values of their JSON files."""

from __future__ import annotations

import html
import math
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.numbers import number as fmt  # noqa: F401 - the one number formatter, under the pages' name

PAGE_CSS = """*{box-sizing:border-box}body{font-family:system-ui,sans-serif;margin:0 auto;padding:1em 1.2em;
max-width:1400px;line-height:1.4;overflow-wrap:anywhere}table{border-collapse:collapse;font-size:0.85em;margin:0}
.tbl{overflow-x:auto;max-width:100%;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 6px;text-align:left;
vertical-align:top;overflow-wrap:normal}th{background:#f3f3f3}img{max-width:100%;height:auto;border:1px solid #ddd}
figure{margin:0;min-width:0}figure img{width:100%}
figcaption{font-size:0.85em;color:#333}.figs{display:grid;gap:1em;margin:1em 0;
grid-template-columns:repeat(auto-fill,minmax(min(100%,360px),1fr))}
.figs:has(>figure:only-child){grid-template-columns:minmax(0,760px)}
.figs:has(>figure:nth-child(2):last-child){grid-template-columns:repeat(auto-fit,minmax(min(100%,360px),1fr))}
pre{background:#f7f7f7;padding:0.6em;
overflow-x:auto;font-size:0.8em;max-width:100%}code{overflow-wrap:anywhere}details{margin:1em 0}
summary{cursor:pointer;font-weight:600}.flag{border-left:4px solid #D55E00;background:#fff4ec;padding:0.4em 0.8em;
margin:0.6em 0}.badge{display:inline-block;padding:0 0.4em;border-radius:3px;color:#fff;font-size:0.85em}
.badge.dark{color:#000}.thumbs{display:flex;flex-wrap:wrap;gap:0.5em}.thumbs figure{width:150px}"""


def json_safe(value: Any) -> Any:
    """``value`` as strict JSON: NaN and infinities None, numpy scalars Python numbers, tuples lists, keys and
    anything else unknown (a path) strings."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if value is None or isinstance(value, (bool, int, str)):
        return value
    return str(value)


def slug(text: str) -> str:
    """A file-name-safe form of ``text`` (letters, digits, ``_.-``; at most 80 characters)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_")[:80]


@dataclass(frozen=True)
class Rich:
    """A table cell whose markdown and HTML differ (a link, a badge); ``html`` is already HTML."""

    md: str
    html: str


Cell = str | Rich


def link(text: str, href: str) -> Rich:
    """``text`` linking to ``href`` (a relative URL), in both forms."""
    return Rich(f"[{text.replace(']', '')}]({href})", f'<a href="{html.escape(href)}">{html.escape(text)}</a>')


def join_cells(parts: Iterable[Cell], sep: str = " ") -> Rich:
    """The cells as one cell, ``sep`` between them."""
    items = [p if isinstance(p, Rich) else Rich(p, html.escape(p)) for p in parts]
    return Rich(sep.join(p.md for p in items), html.escape(sep).join(p.html for p in items))


def _md_cell(c: Cell) -> str:
    return (c.md if isinstance(c, Rich) else c).replace("|", "\\|")


def _html_cell(c: Cell) -> str:
    return c.html if isinstance(c, Rich) else html.escape(c)


def table(header: Sequence[str], rows: Sequence[Sequence[Cell]]) -> tuple[list[str], list[str]]:
    """A table as (markdown blocks, HTML fragments); plain cells are text (escaped here), :class:`Rich` cells
    carry their own markdown and HTML. The HTML table scrolls inside its own box, never the page."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
    md = ["\n".join(lines)]  # one markdown block: no blank lines inside a table
    h = ['<div class="tbl"><table><thead><tr>' + "".join(f"<th>{html.escape(c)}</th>" for c in header)
         + "</tr></thead><tbody>"]
    h += ["<tr>" + "".join(f"<td>{_html_cell(c)}</td>" for c in row) + "</tr>" for row in rows]
    h.append("</tbody></table></div>")
    return md, h


@dataclass
class Section:
    """One titled section of a document, as markdown blocks and HTML fragments in the same order."""

    title: str
    md: list[str] = field(default_factory=list)
    html: list[str] = field(default_factory=list)

    def para(self, text: str) -> None:
        """A paragraph of plain text."""
        self.md.append(text)
        self.html.append(f"<p>{html.escape(text)}</p>")

    def add_table(self, header: Sequence[str], rows: Sequence[Sequence[Cell]]) -> None:
        md, h = table(header, rows)
        self.md += md
        self.html += h

    def figure(self, path: Path, caption: str, base: Path | None = None, links: Iterable[Rich] = ()) -> None:
        """An image with its caption (and ``links`` after it, e.g. to the run pages of the runs it shows); linked
        relative to ``base`` (the document's folder), by default as ``figures/<name>``. Consecutive figures stand
        in one grid on the HTML page."""
        rel = Path(os.path.relpath(path, base)).as_posix() if base is not None else f"figures/{path.name}"
        extra = list(links)
        self.md.append(f"![{caption}]({rel})" + ("\n\n" + " ".join(x.md for x in extra) if extra else ""))
        more = (" " + " ".join(x.html for x in extra)) if extra else ""
        self.html.append(f'<figure><a href="{html.escape(rel)}"><img src="{html.escape(rel)}" '
                         f'alt="{html.escape(caption)}"></a><figcaption>{html.escape(caption)}{more}'
                         "</figcaption></figure>")

    def raw_html(self, fragment: str, md: str | None = None) -> None:
        """An HTML fragment (already HTML) and, when given, its markdown form."""
        self.html.append(fragment)
        if md is not None:
            self.md.append(md)


def grid_figures(fragments: Iterable[str]) -> list[str]:
    """The fragments with every run of consecutive ``<figure>`` fragments wrapped in one ``<div class="figs">``."""
    out: list[str] = []
    run: list[str] = []
    for frag in [*fragments, ""]:
        if frag.startswith("<figure"):
            run.append(frag)
            continue
        if run:
            out.append('<div class="figs">' + "".join(run) + "</div>")
            run = []
        if frag:
            out.append(frag)
    return out


def markdown_page(title: str, intro: Iterable[str], sections: Iterable[Section]) -> str:
    """``# title``, the intro paragraphs, then every section under ``## title``."""
    lines = [f"# {title}", ""]
    for text in intro:
        lines += [text, ""]
    for sec in sections:
        lines += [f"## {sec.title}", ""] + [x for item in sec.md for x in (item, "")]
    return "\n".join(lines)


def html_page(heading: str, intro_html: Iterable[str], sections: Iterable[Section], title: str | None = None) -> str:
    """A standalone HTML page titled ``title`` (default ``heading``): ``<h1>heading</h1>``, the intro fragments
    (already HTML), then every section."""
    body = [f"<h1>{html.escape(heading)}</h1>", *intro_html]
    for sec in sections:
        body.append(f'<h2 id="{slug(sec.title).lower()}">{html.escape(sec.title)}</h2>')
        body += grid_figures(sec.html)
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{html.escape(title or heading)}</title><style>{PAGE_CSS}</style></head><body>\n"
        + "\n".join(body)
        + "\n</body></html>\n"
    )
