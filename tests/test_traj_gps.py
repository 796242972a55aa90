"""GPS: ENU round trip, the four readers, and scoring a drifting monocular estimate against noisy GPS."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _traj_fixtures import monocular_estimate, trail

from harness.errors import TrajectoryError
from harness.formats.gps import read_gps
from harness.formats.gps_bag import read_bag_navsatfix
from harness.formats.gps_csv import read_gps_csv, write_gps_csv
from harness.formats.navsat_csv import read_navsat_csv
from harness.formats.nmea import read_nmea
from harness.formats.tum import write_tum
from harness.traj.api import evaluate_gps
from harness.traj.gps import EnuOrigin, accuracy_weights, from_enu, reject_outliers, to_enu
from harness.types.gps import GpsFixes

ORIGIN = EnuOrigin(49.2781, -122.9199, 350.0)  # Burnaby Mountain


def _gps_from_enu(t: np.ndarray, enu: np.ndarray, acc: float = 1.5) -> GpsFixes:
    lat, lon, alt = from_enu(enu, ORIGIN)
    return GpsFixes(t, lat, lon, alt, np.full(len(t), acc))


def test_latlon_enu_latlon_round_trip() -> None:
    rng = np.random.default_rng(0)
    enu = rng.uniform(-3000, 3000, (1000, 3)) * [1, 1, 0.05]
    fixes = _gps_from_enu(np.arange(1000.0), enu)
    back, origin = to_enu(fixes, ORIGIN)
    assert np.allclose(back, enu, atol=1e-6)
    lat, lon, alt = from_enu(back, origin)
    assert np.allclose(lat, fixes.latitude_deg, atol=1e-11) and np.allclose(lon, fixes.longitude_deg, atol=1e-11)
    assert np.allclose(alt, fixes.altitude_m, atol=1e-6)
    # 0.001 deg of latitude is ~111 m north of the origin; ENU is about the first fix by default
    f2 = GpsFixes(np.array([0.0, 1.0]), np.array([49.0, 49.001]), np.array([-122.0, -122.0]), np.zeros(2), np.ones(2))
    e2, o2 = to_enu(f2)
    assert o2.latitude_deg == 49.0 and np.allclose(e2[0], 0) and e2[1, 1] == pytest.approx(111.2, abs=0.2)


def test_outlier_rejection_and_weights() -> None:
    t = np.arange(40.0)
    enu = np.column_stack((t * 20.0, np.zeros(40), np.zeros(40)))  # fast (20 m/s) straight motion is kept
    enu[7] += [0, 30.0, 0]  # multipath jump
    acc = np.full(40, 2.0)
    acc[12] = 40.0
    keep = reject_outliers(enu, t, acc, max_accuracy_m=10.0)
    assert np.flatnonzero(~keep).tolist() == [7, 12]
    w = accuracy_weights(np.array([1.0, 2.0, np.nan]))
    assert w.tolist() == [1.0, 0.25, 0.625]


def test_gps_csv_round_trip(tmp_path: Path) -> None:
    fixes = GpsFixes(np.array([1.5, 2.5]), np.array([49.1, 49.2]), np.array([-122.1, -122.2]),
                     np.array([300.25, np.nan]), np.array([np.nan, 3.0]))
    write_gps_csv(tmp_path / "gps.csv", fixes)
    assert (tmp_path / "gps.csv").read_text().splitlines()[0] == \
        "timestamp,latitude,longitude,altitude,horizontal_accuracy_m"
    back = read_gps_csv(tmp_path / "gps.csv")
    for a, b in zip((back.timestamps_s, back.latitude_deg, back.longitude_deg, back.altitude_m,
                     back.horizontal_accuracy_m), (fixes.timestamps_s, fixes.latitude_deg, fixes.longitude_deg,
                                                    fixes.altitude_m, fixes.horizontal_accuracy_m)):
        assert np.array_equal(a, b, equal_nan=True)
    (tmp_path / "bad.csv").write_text("timestamp,lat,lon\n1,2,3\n")
    with pytest.raises(TrajectoryError, match=r"bad\.csv.*missing column.*latitude"):
        read_gps_csv(tmp_path / "bad.csv")
    (tmp_path / "dup.csv").write_text("timestamp,latitude,longitude\n1,49,-122\n1,49,-122\n")
    with pytest.raises(TrajectoryError, match=r"dup\.csv.*duplicate timestamps"):
        read_gps_csv(tmp_path / "dup.csv")


def _nmea(body: str) -> str:
    cs = 0
    for ch in body:
        cs ^= ord(ch)
    return f"${body}*{cs:02X}"


def test_nmea_gga_rmc_gst(tmp_path: Path) -> None:
    lines = [
        _nmea("GPRMC,123519.00,A,4916.6860,N,12255.1940,W,0.5,54.7,130526,,,A"),
        _nmea("GPGGA,123519.00,4916.6860,N,12255.1940,W,1,08,0.9,345.4,M,-16.8,M,,"),
        _nmea("GPGST,123519.00,1.2,0.9,0.7,30.0,1.0,2.0,3.0"),
        _nmea("GNGGA,123520.00,4916.6900,N,12255.1900,W,1,08,0.9,345.9,M,-16.8,M,,"),
        "$GPGGA,123521.00,4916.7000,N,12255.1800,W,1,08,0.9,346.0,M,-16.8,M,,*00",  # bad checksum
        _nmea("GPGGA,123522.00,,,,,0,00,99.9,,M,,M,,"),  # no fix
    ]
    (tmp_path / "log.nmea").write_text("\n".join(lines) + "\n")
    fixes = read_nmea(tmp_path / "log.nmea")
    assert len(fixes) == 2
    assert fixes.latitude_deg[0] == pytest.approx(49 + 16.6860 / 60, abs=1e-12)
    assert fixes.longitude_deg[0] == pytest.approx(-(122 + 55.1940 / 60), abs=1e-12)
    assert fixes.altitude_m[0] == pytest.approx(345.4 - 16.8)
    assert fixes.horizontal_accuracy_m[0] == pytest.approx(np.sqrt((1.0 + 4.0) / 2))
    import datetime as dt

    day = dt.datetime(2026, 5, 13, tzinfo=dt.UTC).timestamp()
    assert fixes.timestamps_s.tolist() == [day + 12 * 3600 + 35 * 60 + 19, day + 12 * 3600 + 35 * 60 + 20]
    assert read_gps(tmp_path / "log.nmea").latitude_deg.tolist() == fixes.latitude_deg.tolist()


def test_navsat_csv_rostopic_style(tmp_path: Path) -> None:
    header = ("%time,field.header.seq,field.header.stamp,field.header.frame_id,field.status.status,"
              "field.status.service,field.latitude,field.longitude,field.altitude,"
              + ",".join(f"field.position_covariance{i}" for i in range(9)) + ",field.position_covariance_type")
    cov = "4.0,0,0,0,9.0,0,0,0,16.0"
    rows = [header,
            f"1400000000000000000,1,1400000000100000000,gps,0,1,49.1,-122.1,300.0,{cov},2",
            f"1400000000200000000,2,1400000000300000000,gps,-1,1,0,0,0,{cov},2",
            f"1400000000400000000,3,1400000000500000000,gps,0,1,49.2,-122.2,301.0,{cov},2"]
    (tmp_path / "navsat_fix.csv").write_text("\n".join(rows) + "\n")
    fixes = read_navsat_csv(tmp_path / "navsat_fix.csv")
    assert len(fixes) == 2  # status -1 = no fix dropped
    assert fixes.timestamps_s[0] == pytest.approx(1400000000.1)
    assert fixes.horizontal_accuracy_m[0] == pytest.approx(np.sqrt(6.5))
    assert read_gps(tmp_path / "navsat_fix.csv").latitude_deg.tolist() == [49.1, 49.2]


def test_ros2_bag_navsatfix(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    NavSatFix = ts.types["sensor_msgs/msg/NavSatFix"]
    Status = ts.types["sensor_msgs/msg/NavSatStatus"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    bag = tmp_path / "bag"
    with Writer(bag, version=8) as w:
        conn = w.add_connection("/gps/fix", NavSatFix.__msgtype__, typestore=ts)
        for k in range(5):
            msg = NavSatFix(Header(Time(1700000000 + k, 250000000), "gps"), Status(-1 if k == 2 else 0, 1),
                            49.0 + k * 1e-5, -122.0, 300.0 + k, np.diag([1.0, 4.0, 9.0]).reshape(9), 2)
            w.write(conn, (1700000000 + k) * 10**9, ts.serialize_cdr(msg, NavSatFix.__msgtype__))
    fixes = read_bag_navsatfix(bag)
    assert len(fixes) == 4 and fixes.timestamps_s[0] == pytest.approx(1700000000.25)
    assert fixes.altitude_m.tolist() == [300.0, 301.0, 303.0, 304.0]
    assert fixes.horizontal_accuracy_m[0] == pytest.approx(np.sqrt(2.5))
    with pytest.raises(TrajectoryError, match="no sensor_msgs/NavSatFix"):
        read_bag_navsatfix(bag, topic="/other")


@pytest.fixture(scope="module")
def gps_case() -> tuple[GpsFixes, object]:
    """600 m trail; GPS at 5 Hz with 1.5 m horizontal / 3 m vertical noise and 3 spikes; a monocular estimate at
    10 Hz with scale 0.37 whose est->GPS scale grows 2 %/100 m."""
    ref = trail(6000)
    rng = np.random.default_rng(3)
    g = ref.subset(slice(0, None, 2))
    enu = g.positions + rng.normal(0, 1.0, g.positions.shape) * [1.5, 1.5, 3.0]
    enu[[100, 1000, 2000]] += [60.0, -70.0, 0.0]
    fixes = _gps_from_enu(g.timestamps_s, enu, acc=1.5)
    est = monocular_estimate(ref, noise_m=0.02, drift_pct_per_100m=2.0)
    return fixes, est


def test_evaluate_gps_recovers_scale_drift(gps_case) -> None:
    fixes, est = gps_case
    res = evaluate_gps(fixes, est, window_m=50.0)
    assert res.n_rejected == 3 and res.n_matched == len(est) - 1
    d = res.drift
    assert d is not None and d.drift_pct_per_100m == pytest.approx(2.0, abs=0.3)
    good = np.isfinite(d.scale)
    assert np.allclose(d.scale[good], 0.37 * 1.02 ** (d.window_center_m[good] / 100), rtol=0.05)
    assert res.gps_error_floor_m == pytest.approx(1.5)
    hor = evaluate_gps(fixes, est, window_m=50.0, horizontal=True)
    assert hor.ape_sim3.rmse < res.ape_sim3.rmse  # altitude noise (3 m) left out
    assert hor.drift is not None and hor.drift.drift_pct_per_100m == pytest.approx(2.0, abs=0.3)


def test_evaluate_gps_errors(gps_case) -> None:
    fixes, est = gps_case
    with pytest.raises(TrajectoryError, match="--t-offset"):
        evaluate_gps(fixes, est.shifted(1e5), est_name="est.tum")
    res = evaluate_gps(fixes, est, window_m=5000.0)
    # the library names the argument; the command that called it names its own option (eval gps: --window-m)
    assert res.drift is None and res.note_field == "window_m" and "shorter than one 5000 m window" in res.note
    assert res.windowed_reason() == res.note and "--window-m" not in res.note


def test_cli_gps_json(tmp_path: Path, gps_case) -> None:
    from typer.testing import CliRunner

    from harness.cli.main import app

    fixes, est = gps_case
    write_gps_csv(tmp_path / "gps.csv", fixes)
    write_tum(tmp_path / "est.tum", est)
    res = CliRunner().invoke(app, ["eval", "gps", str(tmp_path / "gps.csv"), str(tmp_path / "est.tum"),
                                   "--window-m", "50", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert {"n_matched", "scale_per_window", "scale_drift_pct_per_100m", "scale_ratio_last_first",
            "ape_sim3"} <= set(d)
    assert d["scale_drift_pct_per_100m"] == pytest.approx(2.0, abs=0.5)
    assert set(d["ape_sim3"]) == {"rmse", "mean", "median", "std", "min", "max", "sse"}
    assert len(d["scale_per_window"]) >= 20
    table = CliRunner().invoke(app, ["eval", "gps", str(tmp_path / "gps.csv"), str(tmp_path / "est.tum")])
    assert table.exit_code == 0 and "scale drift" in table.stdout
