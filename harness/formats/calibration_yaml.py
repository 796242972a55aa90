"""The harness's calibration YAML (``calibrations/*.yaml``): the fields of :class:`harness.calibration.Calibration`
(pixels, ``T_body_cam`` body-from-camera row-major 4x4). Errors are :class:`~harness.errors.CalibrationError` naming
the file, the field and what was expected."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from harness.calibration import Calibration
from harness.errors import CalibrationError
from harness.formats.textfile import read_text_file
from harness.formats.yamlio import load_yaml_text


def read_calibration_yaml(path: str | Path) -> Calibration:
    """Read a calibration in our YAML schema."""
    path = Path(path)
    data = parse_yaml(read_yaml_text(path), path)
    if not isinstance(data, dict):
        raise CalibrationError("expected a mapping of calibration fields", file=path)
    return Calibration.from_dict(data, source=path)


def write_calibration_yaml(path: str | Path, calibration: Calibration) -> Path:
    """Write ``calibration`` in our YAML schema (fields in schema order, unset ones and a false ``placeholder``
    left out)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {k: v for k, v in calibration.to_dict().items() if v is not None}
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def read_yaml_text(path: Path) -> str:
    """The UTF-8 text of a calibration file; :class:`CalibrationError` naming it when it is missing, a directory or
    not UTF-8 text (the first bad byte and its offset)."""
    return read_text_file(path, "calibration", CalibrationError, expected="a YAML calibration file")


def parse_yaml(text: str, source: Path, may_repeat: frozenset[str] = frozenset()) -> Any:
    """The YAML of a calibration file (a key given twice refused, except ``may_repeat``); :class:`CalibrationError`
    naming the file, the line and the column when it is not valid YAML."""
    return load_yaml_text(text, source, CalibrationError, may_repeat)
