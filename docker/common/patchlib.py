"""Scripted source edits for the classic images: every edit must apply, or the build stops naming it.

Used by docker/<system>/patch.py as ``from patchlib import Patcher``. An edit that finds nothing to change (upstream
moved on, or the tree was already patched) is an error, so a silent partial patch cannot produce a broken binary.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path


class PatchError(SystemExit):
    pass


class Patcher:
    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.applied = 0

    def _path(self, rel: str) -> Path:
        path = self.root / rel
        if not path.is_file():
            raise PatchError(f"patch: {path} not found (is this the pinned upstream commit?)")
        return path

    def replace(self, rel: str, old: str, new: str, count: int | None = None) -> None:
        """Replace every occurrence of ``old`` (exactly ``count`` of them when given)."""
        path = self._path(rel)
        text = path.read_text(errors="surrogateescape")
        n = text.count(old)
        if n == 0 or (count is not None and n != count):
            raise PatchError(f"patch: {rel}: expected {count or 'some'} occurrence(s) of {old!r}, found {n}")
        path.write_text(text.replace(old, new), errors="surrogateescape")
        self.applied += 1

    def sub(self, rel: str, pattern: str, repl: str, min_count: int = 1, max_count: int = 0) -> None:
        """Regex substitution (multiline) that must match at least ``min_count`` times (at most ``max_count``
        replacements when non-zero)."""
        path = self._path(rel)
        text = path.read_text(errors="surrogateescape")
        new, n = re.subn(pattern, repl, text, count=max_count, flags=re.MULTILINE)
        if n < min_count:
            raise PatchError(f"patch: {rel}: pattern {pattern!r} matched {n} time(s), expected >= {min_count}")
        path.write_text(new, errors="surrogateescape")
        self.applied += 1

    def insert_after_first_include(self, rel: str, lines: str) -> None:
        """Insert ``lines`` after the first ``#include`` line."""
        self.sub(rel, r"^(#include[^\n]*\n)", r"\1" + lines.replace("\\", r"\\") + "\n", min_count=1, max_count=1)

    def done(self, name: str) -> None:
        print(f"patch: {name}: {self.applied} edits applied", file=sys.stderr)
