"""YAML as OpenCV FileStorage writes it (``%YAML:1.0`` directive, ``!!opencv-matrix`` tags), read with PyYAML:
a matrix is its mapping ``{rows, cols, dt, data}`` with the numbers as written."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from harness.errors import DatasetError
from harness.formats.calibration_yaml import parse_yaml, read_yaml_text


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
