"""YAML as OpenCV FileStorage writes it (``%YAML:1.0`` directive, ``!!opencv-matrix`` tags), read with PyYAML:
a matrix is its mapping ``{rows, cols, dt, data}`` with the numbers as written; and the one writer of the
``%YAML:1.0`` settings files of the ORB systems (:func:`opencv_yaml_text`).

What the writer does with what it cannot write as is (:mod:`harness.formats.settings_values`): the comment lines
hold user text (the calibration's name, which may come from an image folder's name), so they are escaped (no line
break or control character survives, the run goes on); keys, string values and numbers are structure the system
acts on, so they are refused instead: a key must be a dotted identifier, a string value printable ASCII without
``"`` or ``\\`` (OpenCV's and PyYAML's escape rules for quoted strings differ, so nothing is escaped there), a real
finite, an integer 32-bit.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from harness.errors import DatasetError, SettingsError
from harness.formats.calibration_yaml import parse_yaml, read_yaml_text
from harness.formats.settings_values import escape_text, int_text, real_text

KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")
STRING = re.compile(r'[ -~]*')  # printable ASCII; '"' and '\' refused separately
#: an entry of :func:`opencv_yaml_text`: ``(key, value)``, or None for a blank line
Entry = tuple[str, int | float | str] | None


def load_yaml_tolerant(path: Path, may_repeat: frozenset[str] = frozenset()) -> Any:
    """Parse YAML, including OpenCV FileStorage files (``%YAML:1.0`` directive, ``!!opencv-matrix`` tags: the
    matrix is read as its mapping ``{rows, cols, dt, data}`` with the numbers as written).

    PyYAML rather than ``cv2.FileStorage``: the latter reads ``dt: f`` matrices as float32, has no anchors and
    raises on an empty file. A key given twice is refused unless it is in ``may_repeat`` (a published file's
    known quirk). Missing file: :class:`DatasetError`; not text or not valid YAML: :class:`CalibrationError` naming
    the file (and the line and column)."""
    if not path.exists():
        raise DatasetError("file not found", file=path)
    text = read_yaml_text(path)
    text = re.sub(r"^%YAML[: ]\s*1\.\d+\s*$", "", text, count=1, flags=re.M)
    return parse_yaml(text.replace("!!opencv-matrix", ""), path, may_repeat)


def opencv_value(key: str, value: int | float | str) -> str:
    """One scalar as it is written after ``key:``: an int (a bool as 0/1) in 32 bits, a finite real with a ``.``
    or an exponent, a string double-quoted (printable ASCII without ``"`` and ``\\``, else refused)."""
    if isinstance(value, bool | int):
        return int_text(key, int(value))
    if isinstance(value, float):
        return real_text(key, value)
    if isinstance(value, str):
        if not STRING.fullmatch(value) or '"' in value or "\\" in value:
            raise SettingsError(f"{value!r} cannot be written as an OpenCV YAML string", field=key,
                                expected='printable ASCII without " or \\')  # fmt: skip
        return f'"{value}"'
    raise SettingsError(f"{value!r} is not a number or a string", field=key, expected="int, float or str")


def opencv_yaml_text(entries: Iterable[Entry], comments: Iterable[str] = ()) -> str:
    """A ``%YAML:1.0`` file as OpenCV's FileStorage reads it: the directive, one ``# `` line per comment (escaped:
    user text cannot end its line) and a blank line, then ``key: value`` per entry (None: a blank line). A bad
    key, a key given twice or a value that cannot be written is a :class:`SettingsError` naming the key."""
    lines = ["%YAML:1.0", *(f"# {escape_text(c)}" for c in comments)]
    if len(lines) > 1:
        lines.append("")
    seen: set[str] = set()
    for entry in entries:
        if entry is None:
            lines.append("")
            continue
        key, value = entry
        if not KEY.fullmatch(key):
            raise SettingsError(f"{key!r} is not a settings key", field=key, expected="a dotted identifier")
        if key in seen:
            raise SettingsError("key given twice", field=key, expected="each key once")
        seen.add(key)
        lines.append(f"{key}: {opencv_value(key, value)}")
    return "\n".join(lines) + "\n"
