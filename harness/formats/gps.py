"""GPS logs in any supported format: the harness's CSV (:mod:`harness.formats.gps_csv`), a navsat CSV
(:mod:`harness.formats.navsat_csv`), NMEA text (:mod:`harness.formats.nmea`) or a ROS bag
(:mod:`harness.formats.gps_bag`); given or detected from the file. Errors are :class:`~harness.errors.TrajectoryError`
naming the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.errors import TrajectoryError
from harness.formats.gps_bag import read_bag_navsatfix
from harness.formats.gps_csv import GPS_CSV_HEADER, read_gps_csv
from harness.formats.navsat_csv import read_navsat_csv
from harness.formats.nmea import read_nmea
from harness.types.gps import GpsFixes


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
