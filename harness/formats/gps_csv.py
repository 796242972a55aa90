"""The harness's GPS CSV: header ``timestamp,latitude,longitude,altitude,horizontal_accuracy_m`` (seconds, WGS84
degrees, ellipsoidal metres, 1-sigma metres; empty = unknown), and the CSV row reader the GPS CSV formats share.
Horizontal accuracy from a covariance is sqrt((var_east + var_north) / 2), the per-axis 1-sigma, in every GPS
reader. Errors are :class:`~harness.errors.TrajectoryError` naming the file."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from harness.errors import TrajectoryError
from harness.formats.text import check_row_lengths
from harness.types.gps import GpsFixes

GPS_CSV_HEADER = ("timestamp", "latitude", "longitude", "altitude", "horizontal_accuracy_m")


def cell_float(text: str) -> float:
    text = text.strip()
    return float(text) if text and text.lower() != "nan" else math.nan


def csv_rows(path: Path) -> tuple[list[list[str]], list[int]]:
    """The non-blank CSV rows of a text file and each one's 1-based line number (clean error for binary files)."""
    if path.is_dir():
        raise TrajectoryError("is a directory, not a GPS file", file=path, hint="pass the file (or --gps-format bag)")
    rows: list[list[str]] = []
    numbers: list[int] = []
    try:
        with path.open(newline="", encoding="utf-8-sig") as f:
            reader = csv.reader(f)
            for row in reader:
                if row and any(c.strip() for c in row):
                    rows.append(row)
                    numbers.append(reader.line_num)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryError(f"is not a CSV text file: {exc}", file=path,
                              expected="a GPS CSV with a header row") from None
    return rows, numbers


def read_gps_csv(path: str | Path) -> GpsFixes:
    """Read our GPS CSV (see module docstring); validates the fixes."""
    path = Path(path)
    if not path.is_file():
        raise TrajectoryError("GPS file does not exist", file=path, hint="check the path")
    rows, line_no = csv_rows(path)
    if not rows:
        raise TrajectoryError("is empty", file=path, expected="header " + ",".join(GPS_CSV_HEADER))
    header = [h.strip() for h in rows[0]]
    missing = [c for c in GPS_CSV_HEADER[:3] if c not in header]
    if missing:
        raise TrajectoryError(f"missing column(s) {', '.join(missing)}", file=path, field=missing[0],
                              expected="header " + ",".join(GPS_CSV_HEADER))
    check_row_lengths(rows, line_no, path)
    cols = [header.index(c) if c in header else None for c in GPS_CSV_HEADER]
    data = np.full((len(rows) - 1, 5), np.nan)
    for k, row in enumerate(rows[1:]):
        for j, c in enumerate(cols):
            if c is not None and c < len(row):
                try:
                    data[k, j] = cell_float(row[c])
                except ValueError:
                    raise TrajectoryError(f"line {line_no[k + 1]}: '{row[c]}' is not a number", file=path,
                                          field=GPS_CSV_HEADER[j]) from None
    return GpsFixes(*data.T.copy()).validate(str(path), lines=np.asarray(line_no[1:]))


def write_gps_csv(path: str | Path, fixes: GpsFixes) -> None:
    """Write our GPS CSV at full precision (empty cells for NaN)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = (fixes.timestamps_s, fixes.latitude_deg, fixes.longitude_deg, fixes.altitude_m,
            fixes.horizontal_accuracy_m)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(GPS_CSV_HEADER)
        for row in zip(*(np.asarray(c, dtype=np.float64).tolist() for c in cols)):
            w.writerow(["" if math.isnan(v) else repr(v) for v in row])
