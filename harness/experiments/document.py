"""Building blocks of the generated documents (the sweep report, its study section, the failure map): a section
kept as markdown and HTML side by side, tables, figures, number formatting, the page around the sections, and the
values of their JSON files."""

from __future__ import annotations

import html
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

PAGE_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse;
font-size:0.85em;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 6px;text-align:left}th{background:#f3f3f3}
img{max-width:100%;border:1px solid #ddd}figure{margin:1em 0}pre{background:#f7f7f7;padding:0.6em;overflow-x:auto;
font-size:0.8em}"""


def fmt(v: float | None, digits: int = 4) -> str:
    """``v`` with ``digits`` significant digits; an en dash for None, NaN or an infinity."""
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:.{digits}g}"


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


def table(header: list[str], rows: list[list[str]]) -> tuple[list[str], list[str]]:
    """A table as (markdown blocks, HTML fragments); cells are plain text (escaped here)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
    md = ["\n".join(lines)]  # one markdown block: no blank lines inside a table
    h = ["<table><thead><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in header) + "</tr></thead><tbody>"]
    h += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows]
    h.append("</tbody></table>")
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

    def add_table(self, header: list[str], rows: list[list[str]]) -> None:
        md, h = table(header, rows)
        self.md += md
        self.html += h

    def figure(self, path: Path, caption: str, base: Path | None = None) -> None:
        """An image with its caption; linked relative to ``base`` (the document's folder), by default as
        ``figures/<name>``."""
        rel = path.relative_to(base).as_posix() if base is not None else f"figures/{path.name}"
        self.md.append(f"![{caption}]({rel})")
        self.html.append(f'<figure><img src="{html.escape(rel)}" alt="{html.escape(caption)}"><figcaption>'
                         f"{html.escape(caption)}</figcaption></figure>")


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
        body.append(f"<h2>{html.escape(sec.title)}</h2>")
        body += sec.html
    return (
        "<!DOCTYPE html>\n<html><head><meta charset='utf-8'>"
        f"<title>{html.escape(title or heading)}</title><style>{PAGE_CSS}</style></head><body>\n"
        + "\n".join(body)
        + "\n</body></html>\n"
    )
