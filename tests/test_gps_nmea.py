"""NMEA 0183 reading on the variants real receivers and loggers write: GN/GP talkers, a midnight (and year-end)
rollover, empty fields, bad checksums, logger prefixes, positions without a hemisphere letter."""

from __future__ import annotations

import datetime as dt
import logging
import math
from pathlib import Path

import pytest

from harness.errors import TrajectoryError
from harness.formats.gps import read_gps
from harness.formats.nmea import read_nmea


def _nmea(body: str) -> str:
    cs = 0
    for ch in body:
        cs ^= ord(ch)
    return f"${body}*{cs:02X}"


def _write(tmp_path: Path, lines: list[str], name: str = "log.nmea") -> Path:
    p = tmp_path / name
    p.write_text("\r\n".join(lines) + "\r\n")  # receivers end sentences with CR LF
    return p


def test_rollover_across_midnight_and_year_end_mixed_talkers(tmp_path: Path) -> None:
    p = _write(tmp_path, [
        _nmea("GNRMC,235959.50,A,4916.6860,N,12255.1940,W,0.5,54.7,311226,,,A,V"),  # NMEA 4.1: nav status field
        _nmea("GNGGA,235959.50,4916.6860,N,12255.1940,W,4,12,0.6,345.4,M,-16.8,M,1.0,0000"),
        _nmea("GPGGA,000000.50,4916.6870,N,12255.1950,W,4,12,0.6,345.5,M,-16.8,M,1.0,0000"),
        _nmea("GNRMC,000000.50,A,4916.6870,N,12255.1950,W,0.5,54.7,010127,,,A,V"),
        _nmea("GLGGA,000001.50,4916.6880,S,12255.1960,E,5,12,0.6,345.6,M,-16.8,M,1.0,0000"),
    ])
    fixes = read_nmea(p)
    new_year = dt.datetime(2027, 1, 1, tzinfo=dt.UTC).timestamp()
    assert fixes.timestamps_s.tolist() == [new_year - 0.5, new_year + 0.5, new_year + 1.5]
    assert fixes.latitude_deg[2] == pytest.approx(-(49 + 16.6880 / 60), abs=1e-12)  # S and E signs
    assert fixes.longitude_deg[2] == pytest.approx(122 + 55.1960 / 60, abs=1e-12)
    assert fixes.altitude_m.tolist() == pytest.approx([345.4 - 16.8, 345.5 - 16.8, 345.6 - 16.8])


def test_empty_fields(tmp_path: Path) -> None:
    p = _write(tmp_path, [
        _nmea("GPRMC,120000,A,4916.686,N,12255.194,W,,,130526,,"),  # date, no speed/course
        _nmea("GPGGA,120000,4916.686,N,12255.194,W,1,08,0.9,,M,,M,,"),  # no altitude
        _nmea("GPGGA,120001,4916.687,N,12255.195,W,1,08,0.9,340.0,M,,M,,"),  # no geoid separation: MSL
        _nmea("GPGST,120001,,,,,,,"),  # no sigmas
        _nmea("GPRMC,120002,A,4916.688,N,12255.196,W,,,130526,,"),  # RMC only: no altitude
        _nmea("GPGGA,120003,,,,,1,08,0.9,340.0,M,,M,,"),  # quality 1 but no position
        _nmea("GPRMC,120004,V,,,,,,,130526,,,N"),  # void
    ])
    fixes = read_nmea(p)
    day = dt.datetime(2026, 5, 13, tzinfo=dt.UTC).timestamp()
    assert fixes.timestamps_s.tolist() == [day + 43200, day + 43201, day + 43202]
    assert math.isnan(fixes.altitude_m[0]) and fixes.altitude_m[1] == 340.0 and math.isnan(fixes.altitude_m[2])
    assert all(math.isnan(a) for a in fixes.horizontal_accuracy_m)


def test_bad_lines_are_skipped_and_counted(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    good = _nmea("GPGGA,120002,4916.688,N,12255.196,W,1,08,0.9,1.0,M,0.0,M,,")
    p = _write(tmp_path, [
        "1715600000.100 " + _nmea("GPGGA,120000,4916.686,N,12255.194,W,1,08,0.9,1.0,M,0.0,M,,"),  # logger prefix
        "$GPGGA,120001,4916.687,N,12255.195,W,1,08,0.9,1.0,M,0.0,M,,",  # no checksum: accepted
        good[:-2] + ("00" if good[-2:] != "00" else "01"),  # wrong checksum
        "$GPGGA,120003,4916.689,N,12255.197,W,1,08,0.9,1.0,M,0.0,M,,*ZZ",  # checksum not hex
        _nmea("GPGGA,120004,49x6.690,N,12255.198,W,1,08,0.9,1.0,M,0.0,M,,"),  # garbled number, valid checksum
        _nmea("GPGGA,120005,4916.691,,12255.199,W,1,08,0.9,1.0,M,0.0,M,,"),  # no hemisphere letter
        _nmea("GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00"),  # other sentences ignored
        "garbage without a dollar",
        _nmea("GPGGA,120006,4916.692,N,12255.200,W,1,08,0.9,1.0,M,0.0,M,,"),
    ])
    with caplog.at_level(logging.WARNING, logger="harness.formats.nmea"):
        fixes = read_nmea(p)
    assert [t % 86400 for t in fixes.timestamps_s] == [43200, 43201, 43206]  # no RMC: seconds of the day
    assert "skipped 3 malformed or bad-checksum NMEA sentences" in caplog.text
    assert "no RMC date" in caplog.text
    assert read_gps(p).timestamps_s.tolist() == fixes.timestamps_s.tolist()  # detected as NMEA


def test_date_argument_and_no_fix(tmp_path: Path) -> None:
    p = _write(tmp_path, [_nmea("GPGGA,000010,4916.686,N,12255.194,W,1,08,0.9,1.0,M,0.0,M,,")])
    base = dt.datetime(2024, 2, 29, tzinfo=dt.UTC).timestamp()
    assert read_nmea(p, date=dt.date(2024, 2, 29)).timestamps_s.tolist() == [base + 10]
    none = _write(tmp_path, [_nmea("GPGGA,000010,,,,,0,00,99.9,,M,,M,,"), _nmea("GPRMC,000010,V,,,,,,,010124,,,N")],
                  name="nofix.nmea")
    with pytest.raises(TrajectoryError, match=r"nofix\.nmea.*no GGA/RMC sentence with a valid fix"):
        read_nmea(none)
