"""Times files (``times.txt``): one line per image, timestamps in seconds; ``#`` comments and blank lines ignored.

Accepted layouts: ``t`` (KITTI, the canonical layout), ``id t [exposure_ms]`` (TUM monoVO / DSO, ``id`` an integer
counter) and ``t filename`` (TUM RGB-D lists); commas count as separators. Errors are
:class:`~harness.errors.DatasetError` naming the file. Light to import (numpy only at import time): system child
processes read their input's times with it. :func:`check_timestamps` is the one check of a sequence's frame times.
:func:`read_time_list` reads the published multi-camera layouts' lists (``t`` or ``sec nsec`` a line).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

EXPECTED = "one timestamp in seconds per line"


def _error(message: str, path: str | Path, **kw: str) -> Exception:
    from harness.errors import DatasetError

    return DatasetError(message, file=path, **kw)


def _read_text(path: Path) -> str:
    """The text of a times file; a leading UTF-8 byte-order mark is dropped (editors on Windows write one: it is
    the encoding's, not the first timestamp's, and every text reader of the harness reads it so); bytes that are not
    UTF-8 are an error naming the first and its offset."""
    data = path.read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        from harness.errors import DatasetError
        from harness.formats.textfile import decode_utf8

        return decode_utf8(data, path, DatasetError, EXPECTED)


def read_times(path: str | Path, *, increasing: bool = True) -> np.ndarray:
    """Timestamps (seconds, float64) of a times file in any accepted layout (module docstring); with
    ``increasing`` (the default) NaN, duplicate or decreasing times are an error."""
    path = Path(path)
    if not path.is_file():
        raise _error("times file not found", path, expected=EXPECTED)
    rows: list[list[str]] = []
    line_numbers: list[int] = []
    for lineno, line in enumerate(_read_text(path).splitlines(), 1):
        line = line.strip()
        if line and not line.startswith("#"):
            rows.append(line.replace(",", " ").split())
            line_numbers.append(lineno)
    if not rows:
        raise _error("times file is empty", path, expected=EXPECTED)
    for r, lineno in zip(rows, line_numbers):
        if len(r) < len(rows[0]):  # a line cut short (the first one's layout holds for every line)
            raise _error(f"line {lineno}: {len(r)} values, the first data line has {len(rows[0])} (a line cut short?)",
                         path, expected=f"{len(rows[0])} values a line, as the first")  # fmt: skip
    col = 0
    if len(rows[0]) >= 2:
        try:
            float(rows[0][1])
            second_numeric = True
        except ValueError:
            second_numeric = False
        first_is_counter = rows[0][0].isdigit() and all(r[0].isdigit() for r in rows[: min(len(rows), 5)])
        if second_numeric and first_is_counter:
            col = 1
    values = []
    for lineno, r in enumerate(rows, 1):
        try:
            values.append(float(r[col]))
        except (ValueError, IndexError):
            raise _error(f"entry {lineno} ('{' '.join(r)}') has no timestamp in column {col + 1}", path,
                         field="timestamp", expected="seconds") from None
    t = np.asarray(values, dtype=np.float64)
    return check_timestamps(t, path) if increasing else t


def read_time_list(path: Path) -> np.ndarray:
    """One timestamp a line as BotanicGarden and FinnForest list them: seconds (``t``) or seconds and nanoseconds
    (``sec nsec``, two integers); the table conventions are :mod:`harness.formats.text_table`'s. Not checked for
    order (:func:`check_timestamps`)."""
    from harness.formats.text_table import numeric, read_columns

    rows = read_columns(path, 1, "one timestamp (seconds, or 'sec nsec') a line")
    if all(len(r) >= 2 and r[0].isdigit() and r[1].isdigit() for r in rows):
        sec = np.array([int(r[0]) for r in rows], dtype=np.int64)
        nsec = np.array([int(r[1]) for r in rows], dtype=np.int64)
        return sec.astype(np.float64) + nsec.astype(np.float64) * 1e-9
    return numeric(rows, slice(0, 1), path, "seconds")[:, 0]


def check_timestamps(timestamps_s: np.ndarray, source: str | Path, field_name: str = "timestamp") -> np.ndarray:
    """Raise :class:`~harness.errors.DatasetError` on NaN, duplicate or decreasing timestamps (seconds); return
    them as float64."""
    t = np.asarray(timestamps_s, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        bad = int(np.flatnonzero(~np.isfinite(t))[0])
        raise _error(f"timestamp of frame {bad} is not a number", source, field=field_name)
    d = np.diff(t)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])
        kind = "duplicate" if d[i] == 0 else "non-monotonic"
        raise _error(f"{kind} timestamps at frames {i} and {i + 1} ({t[i]:.9f} s, {t[i + 1]:.9f} s)", source,
                     field=field_name, expected="strictly increasing timestamps")
    return t


def write_times(path: str | Path, timestamps_s: np.ndarray | list[float], fmt: str = "%.9f") -> Path:
    """Write one timestamp a line (seconds, ``fmt``: nanoseconds by default, ``%.17g`` for every float64 bit)
    atomically: a temporary file beside ``path``, then renamed, so a present times file is always complete."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text("".join(fmt % t + "\n" for t in np.asarray(timestamps_s, dtype=np.float64).tolist()))
    tmp.replace(path)
    return path


def ns_to_s(ns: np.ndarray) -> np.ndarray:
    """Seconds (float64) of integer nanoseconds, exact to the nanosecond before the float conversion."""
    ns = np.asarray(ns, dtype=np.int64)
    return (ns // 1_000_000_000).astype(np.float64) + (ns % 1_000_000_000).astype(np.float64) * 1e-9
