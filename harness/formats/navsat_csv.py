"""Navsat CSV GPS logs (SFU Mountain's ``navsat_fix`` files, ``rostopic echo -p`` dumps of NavSatFix), columns
found by name. Errors are :class:`~harness.errors.TrajectoryError` naming the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.errors import TrajectoryError
from harness.formats.gps_csv import cell_float, csv_rows
from harness.formats.text import check_row_lengths
from harness.types.gps import GpsFixes


def _find(header: list[str], *keys: str, avoid: tuple[str, ...] = ()) -> int | None:
    low = [h.strip().lower() for h in header]
    for key in keys:
        for i, h in enumerate(low):
            if (h == key or h.endswith("." + key) or h.startswith(key)) and not any(a in h for a in avoid):
                return i
    for key in keys:
        for i, h in enumerate(low):
            if key in h and not any(a in h for a in avoid):
                return i
    return None


def read_navsat_csv(path: str | Path) -> GpsFixes:
    """A navsat CSV with a header row, as in SFU Mountain's ``navsat_fix`` files or ``rostopic echo -p`` dumps.

    Columns are found by name: a time column (``header.stamp``, ``stamp``, ``timestamp``, ``%time``, ``time``; ns
    when the values exceed 1e14, else seconds), ``latitude``, ``longitude``, optional ``altitude``, ``status`` (fixes
    with status < 0 are dropped), and ``position_covariance0``/``4`` or an accuracy column.
    """
    path = Path(path)
    if not path.is_file():
        raise TrajectoryError("GPS file does not exist", file=path, hint="check the path")
    rows, line_no = csv_rows(path)
    if len(rows) < 2:
        raise TrajectoryError("no GPS fixes", file=path, expected="a header row and one fix per line")
    header = rows[0]
    i_t = _find(header, "header.stamp", "stamp", "timestamp", "%time", "time", avoid=("seq", "frame"))
    i_lat = _find(header, "latitude", "lat")
    i_lon = _find(header, "longitude", "lon")
    i_alt = _find(header, "altitude", "alt")
    i_st = _find(header, "status.status", "status", avoid=("service",))
    i_acc = _find(header, "horizontal_accuracy", "accuracy")
    i_c0 = _find(header, "position_covariance0")
    i_c4 = _find(header, "position_covariance4")
    for name, idx in (("timestamp", i_t), ("latitude", i_lat), ("longitude", i_lon)):
        if idx is None:
            raise TrajectoryError("column not found", file=path, field=name, expected=f"a header naming {name}")
    check_row_lengths(rows, line_no, path)
    need = [i for i in (i_t, i_lat, i_lon, i_alt, i_st, i_acc, i_c0, i_c4) if i is not None]
    data = np.full((len(rows) - 1, len(header)), np.nan)
    for k, row in enumerate(rows[1:]):
        for j in need:
            if j < len(row):
                try:
                    data[k, j] = cell_float(row[j])
                except ValueError:
                    raise TrajectoryError(f"line {line_no[k + 1]}: '{row[j]}' is not a number", file=path,
                                          field=header[j]) from None
    t = data[:, i_t]
    t = t * 1e-9 if np.nanmedian(np.abs(t)) > 1e14 else t
    n = len(t)
    if i_acc is not None:
        acc = data[:, i_acc]
    elif i_c0 is not None and i_c4 is not None:
        acc = np.sqrt(np.clip((data[:, i_c0] + data[:, i_c4]) / 2.0, 0, None))
    else:
        acc = np.full(n, np.nan)
    alt = data[:, i_alt] if i_alt is not None else np.full(n, np.nan)
    keep = np.isfinite(data[:, i_lat]) & np.isfinite(data[:, i_lon])
    if i_st is not None:
        no_fix = data[:, i_st] < 0
        if no_fix.any() and not (keep & ~no_fix).any():
            raise TrajectoryError(
                f"all {int(no_fix.sum())} fixes with a position have status < 0 (no fix) and were dropped for it, so "
                "none remain", file=path, field=header[i_st], expected="at least one fix with status >= 0",
                hint="the receiver never had a fix in this recording")
        keep &= ~no_fix
    fixes = GpsFixes(t, data[:, i_lat], data[:, i_lon], alt, acc).subset(keep)
    return fixes.validate(str(path), lines=np.asarray(line_no[1:])[keep])
