"""NMEA 0183 text GPS logs (GGA/RMC/GST sentences) as GPS fixes. Errors are
:class:`~harness.errors.TrajectoryError` naming the file."""

from __future__ import annotations

import datetime as dt
import logging
import math
from pathlib import Path

import numpy as np

from harness.errors import TrajectoryError
from harness.formats.gps_csv import cell_float
from harness.types.gps import GpsFixes

log = logging.getLogger(__name__)


def _nmea_checksum_ok(sentence: str) -> bool:
    if "*" not in sentence:
        return True  # no checksum given
    body, _, cs = sentence[1:].partition("*")
    try:
        want = int(cs[:2], 16)
    except ValueError:
        return False
    got = 0
    for ch in body:
        got ^= ord(ch)
    return got == want


def _nmea_angle(value: str, hemi: str) -> float:
    """Degrees from NMEA ``(d)ddmm.mmmm`` and its hemisphere letter; NaN when either is empty or not N/S/E/W."""
    if not value or hemi not in ("N", "S", "E", "W"):
        return math.nan
    v = float(value)
    deg = math.floor(v / 100.0)
    out = deg + (v - 100.0 * deg) / 60.0
    return -out if hemi in ("S", "W") else out


def _nmea_tod(value: str) -> float:
    if len(value) < 6:
        return math.nan
    return int(value[0:2]) * 3600 + int(value[2:4]) * 60 + float(value[4:])


def read_nmea(path: str | Path, date: dt.date | None = None) -> GpsFixes:
    """Read NMEA 0183 text: GGA (position, ellipsoidal altitude = MSL + geoid separation, fix quality), RMC (date,
    position when there is no GGA for that epoch), GST (lat/lon sigma -> horizontal accuracy). Any talker (GP, GN,
    GL, ...); text before the ``$`` (a logger's timestamp) is ignored. Sentences with a bad checksum, no fix or a
    position without its hemisphere letter are skipped. Timestamps are UTC seconds since the epoch, using the
    first RMC date (or ``date``), with midnight rollovers counted; without a date they are seconds of the day (a
    warning is logged)."""
    path = Path(path)
    if not path.is_file():
        raise TrajectoryError("NMEA file does not exist", file=path, hint="check the path")
    sentences: list[list[str]] = []
    bad = 0
    for line in path.read_text(errors="replace").splitlines():
        k = line.find("$")
        if k < 0:
            continue
        sentence = line[k:].strip()
        if not _nmea_checksum_ok(sentence):
            bad += 1
            continue
        f = sentence[1:].split("*")[0].split(",")
        if f[0][-3:] in ("GGA", "RMC", "GST") and len(f) >= 8:
            sentences.append(f)
    if date is None:
        for f in sentences:
            if f[0][-3:] == "RMC" and len(f) > 9 and len(f[9]) == 6 and f[9].isdigit():
                date = dt.date(2000 + int(f[9][4:6]), int(f[9][2:4]), int(f[9][0:2]))
                break
    base = dt.datetime(date.year, date.month, date.day, tzinfo=dt.UTC).timestamp() if date else 0.0
    epochs: dict[tuple[int, float], dict[str, float]] = {}
    day, last_tod = 0, -1.0
    for f in sentences:
        kind = f[0][-3:]
        try:
            tod = _nmea_tod(f[1])
            if math.isnan(tod):
                continue
            if tod < last_tod - 43200:  # midnight rollover
                day += 1
            last_tod = tod
            rec = epochs.setdefault((day, round(tod, 3)), {"t": base + 86400.0 * day + tod})
            if kind == "GGA" and len(f) >= 10:
                if not f[6] or int(f[6]) == 0:
                    rec["nofix"] = 1.0
                    continue
                rec["lat"] = _nmea_angle(f[2], f[3])
                rec["lon"] = _nmea_angle(f[4], f[5])
                msl = cell_float(f[9])
                sep = cell_float(f[11]) if len(f) > 11 else math.nan
                rec["alt"] = msl + (0.0 if math.isnan(sep) else sep)
            elif kind == "RMC":
                if f[2] != "A":
                    continue
                rec.setdefault("lat", _nmea_angle(f[3], f[4]))
                rec.setdefault("lon", _nmea_angle(f[5], f[6]))
            elif kind == "GST":
                slat, slon = cell_float(f[6]), cell_float(f[7])
                rec["acc"] = math.sqrt((slat ** 2 + slon ** 2) / 2.0)
        except ValueError:
            bad += 1
    if bad:
        log.warning("%s: skipped %d malformed or bad-checksum NMEA sentences", path, bad)
    if date is None:
        log.warning("%s: no RMC date in the file; timestamps are UTC seconds of the day", path)
    rows = [r for r in epochs.values()
            if "lat" in r and "nofix" not in r and math.isfinite(r["lat"]) and math.isfinite(r["lon"])]
    if not rows:
        raise TrajectoryError("no GGA/RMC sentence with a valid fix", file=path, expected="NMEA 0183 text")
    rows.sort(key=lambda r: r["t"])
    arr = np.array([[r["t"], r["lat"], r["lon"], r.get("alt", math.nan), r.get("acc", math.nan)] for r in rows])
    return GpsFixes(*arr.T.copy()).validate(str(path))
