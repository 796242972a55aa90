"""GPS readers and writers: our CSV, NMEA text (GGA/RMC/GST), SFU-style navsat CSV, NavSatFix in ROS bags.

Our CSV: header ``timestamp,latitude,longitude,altitude,horizontal_accuracy_m`` (seconds, WGS84 degrees,
ellipsoidal metres, 1-sigma metres; empty = unknown). Horizontal accuracy from a covariance is
sqrt((var_east + var_north) / 2), the per-axis 1-sigma, everywhere in this module.
"""

from __future__ import annotations

import csv
import datetime as dt
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import TrajectoryError
from harness.formats.text import check_row_lengths
from harness.traj.gps import GpsFixes

log = logging.getLogger(__name__)

GPS_CSV_HEADER = ("timestamp", "latitude", "longitude", "altitude", "horizontal_accuracy_m")


def _num(text: str) -> float:
    text = text.strip()
    return float(text) if text and text.lower() != "nan" else math.nan


def _csv_rows(path: Path) -> tuple[list[list[str]], list[int]]:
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
    rows, line_no = _csv_rows(path)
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
                    data[k, j] = _num(row[c])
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


# ---------------------------------------------------------------- NMEA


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
                msl = _num(f[9])
                sep = _num(f[11]) if len(f) > 11 else math.nan
                rec["alt"] = msl + (0.0 if math.isnan(sep) else sep)
            elif kind == "RMC":
                if f[2] != "A":
                    continue
                rec.setdefault("lat", _nmea_angle(f[3], f[4]))
                rec.setdefault("lon", _nmea_angle(f[5], f[6]))
            elif kind == "GST":
                slat, slon = _num(f[6]), _num(f[7])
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


# ---------------------------------------------------------------- navsat CSV (SFU Mountain, rostopic echo -p)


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
    rows, line_no = _csv_rows(path)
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
                    data[k, j] = _num(row[j])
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


# ---------------------------------------------------------------- ROS bags


def read_bag_navsatfix(path: str | Path, topic: str | None = None) -> GpsFixes:
    """``sensor_msgs/NavSatFix`` messages of a ROS 1 ``.bag`` or ROS 2 bag directory (rosbags AnyReader).

    Time = header stamp; fixes with ``status.status < 0`` (no fix) are dropped; accuracy from the covariance
    (NaN when its type is unknown). ``topic`` selects one topic when the bag has several.
    """
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not path.exists():
        raise TrajectoryError("bag does not exist", file=path, hint="check the path")
    rows: list[tuple[float, float, float, float, float]] = []
    n_no_fix = 0
    try:
        with AnyReader([path]) as reader:
            conns = [c for c in reader.connections if c.msgtype in ("sensor_msgs/msg/NavSatFix",
                                                                     "sensor_msgs/NavSatFix")]
            topics = sorted({c.topic for c in conns})
            if topic is not None:
                conns = [c for c in conns if c.topic == topic]
            elif len(topics) > 1:
                raise TrajectoryError(f"several NavSatFix topics: {', '.join(topics)}", file=path, field="topic",
                                      hint="choose one with --topic")
            if not conns:
                raise TrajectoryError("no sensor_msgs/NavSatFix messages" + (f" on {topic}" if topic else ""),
                                      file=path, field="topic", expected=", ".join(topics) or "a NavSatFix topic")
            for conn, _t, raw in reader.messages(connections=conns):
                msg: Any = reader.deserialize(raw, conn.msgtype)  # a sensor_msgs/NavSatFix dataclass
                if msg.status.status < 0:
                    n_no_fix += 1
                    continue
                stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                cov = np.asarray(msg.position_covariance, dtype=np.float64)
                acc = (math.sqrt(max((cov[0] + cov[4]) / 2.0, 0.0)) if msg.position_covariance_type > 0
                       else math.nan)
                rows.append((stamp, msg.latitude, msg.longitude, msg.altitude, acc))
    except TrajectoryError:
        raise
    except Exception as exc:  # rosbags raises its own hierarchy for corrupt or unsupported bags
        raise TrajectoryError(f"cannot read bag: {exc}", file=path) from exc
    if not rows and n_no_fix:
        raise TrajectoryError(f"all {n_no_fix} NavSatFix messages have status < 0 (no fix) and were dropped for it, "
                              "so none remain", file=path, field="status.status",
                              expected="at least one fix with status >= 0",
                              hint="the receiver never had a fix in this recording" + ("" if topic else
                                   "; or choose another topic with --topic"))
    if not rows:
        raise TrajectoryError("no NavSatFix message with a valid fix", file=path)
    arr = np.array(sorted(rows))
    return GpsFixes(*arr.T.copy()).validate(str(path))


def read_gps(path: str | Path, fmt: str | None = None, *, topic: str | None = None) -> GpsFixes:
    """Read GPS fixes in ``fmt`` ('csv' ours, 'navsat', 'nmea', 'bag'); detected from the file when None."""
    path = Path(path)
    if fmt is None:
        fmt = _detect_gps_format(path)
    readers = {"csv": read_gps_csv, "navsat": read_navsat_csv, "nmea": read_nmea,
               "bag": lambda p: read_bag_navsatfix(p, topic)}
    if fmt in readers:
        return check_track_moves(readers[fmt](path), path)
    raise TrajectoryError(f"unknown GPS format '{fmt}'", file=path, field="format", expected="csv, navsat, nmea, bag")


def check_track_moves(fixes: GpsFixes, source: str | Path) -> GpsFixes:
    """Refuse a track whose fixes all have the same latitude and longitude (a ground truth that never moves cannot
    score anything; all zeros is what a logger writes without a fix); return the fixes."""
    lat, lon = np.asarray(fixes.latitude_deg), np.asarray(fixes.longitude_deg)
    if len(fixes) > 1 and np.all(lat == lat[0]) and np.all(lon == lon[0]):
        zero = lat[0] == 0 and lon[0] == 0
        raise TrajectoryError(
            f"all {len(fixes)} fixes are at the same position (latitude {lat[0]:g}, longitude {lon[0]:g})",
            file=source, field="latitude/longitude", expected="a GPS track that moves",
            hint=("latitude 0, longitude 0 is what a receiver writes without a fix: " if zero else "")
            + "check the file (or --topic) holds the recording's GPS track")
    return fixes


def _detect_gps_format(path: Path) -> str:
    if path.is_dir() or path.suffix in (".bag", ".db3", ".mcap"):
        return "bag"
    if not path.is_file():
        raise TrajectoryError("GPS file does not exist", file=path, hint="check the path")
    with path.open(errors="replace") as f:
        head = f.read(4096)
    if "\x00" in head or head.startswith(("\ufffdPNG", "\x89PNG")):
        raise TrajectoryError("is a binary file, not GPS fixes", file=path,
                              expected="our GPS CSV, a navsat CSV, NMEA text or a ROS bag (--gps-format bag)")
    if "$" in head and ("GGA" in head or "RMC" in head):
        return "nmea"
    first = head.splitlines()[0] if head else ""
    cols = [c.strip() for c in first.split(",")]
    if all(c in cols for c in GPS_CSV_HEADER[:3]):
        return "csv"
    return "navsat"
