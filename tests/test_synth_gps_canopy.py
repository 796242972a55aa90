"""Canopy-degraded GNSS and the long trail (preset ``trail_long``, catalog ``synthetic_trail_long``): the motion
path directly, the GPS simulation on that path (correlated error band, multipath outliers, outages), and the
flagged outliers in a generated sequence. No test renders more than a few small frames."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pymap3d
import pytest

from harness.datasets.canonical import read_canonical
from harness.synth import catalog_params, generate, ground_truth, make_params
from harness.synth.gps import GPS_ERRORS, GPS_ERRORS_HEADER, simulate_gps, simulate_gps_track
from harness.synth.presets import GpsParams

LONG = catalog_params("synthetic_trail_long")


@pytest.fixture(scope="module")
def long_gt():
    return ground_truth(LONG)


def _track(gt, seed: int):
    # the stream generate() uses for seed 0; other seeds check the statistics are not one lucky draw
    return simulate_gps_track(gt.timestamps_s, gt.positions, LONG.gps, np.random.default_rng([seed, 0x6795]))


def test_long_trail_walks_out_300_m_and_back_along_the_path(long_gt) -> None:
    assert (LONG.camera.width, LONG.camera.height) == (640, 480)
    assert LONG.motion.return_leg and LONG.motion.length_m >= 300
    pos = long_gt.positions
    assert long_gt.path_length_m() > 600
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=1) * LONG.fps
    assert 1.2 < np.median(speed) < 1.5  # walking, m/s
    assert np.linalg.norm(pos[-1, :2] - pos[0, :2]) < 2.0
    # the way back runs beside the way out: every return position is within 2 m of some outbound position
    half = len(pos) // 2
    out, back = pos[: half - 20, :2], pos[half + 20 :, :2]
    d = np.array([np.min(np.hypot(*(out[::5] - p).T)) for p in back[::50]])
    assert d.max() < 2.0
    assert np.all(np.abs(pos[:, 2] - 1.4) < 0.05)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_correlated_error_is_in_the_canopy_band(long_gt, seed: int) -> None:
    track = _track(long_gt, seed)
    gm = track.correlated_enu_m
    rms_h = float(np.sqrt(np.mean(gm[:, 0] ** 2 + gm[:, 1] ** 2)))
    assert 3.0 < rms_h < 8.0, rms_h
    clean = ~track.multipath
    e = track.error_enu_m[clean]
    assert 3.0 < float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2))) < 8.0
    # correlated (Gauss-Markov, 40 s): fixes 10 s apart share most of their error, white noise would share none
    t = track.fixes.timestamps_s
    idx = np.searchsorted(t, t + 10.0)
    ok = (idx < len(t)) & (np.abs(t[np.minimum(idx, len(t) - 1)] - t - 10.0) < 0.01)
    a, b = gm[ok, 0], gm[idx[ok], 0]
    assert np.corrcoef(a, b)[0, 1] > 0.5


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_multipath_outliers_and_outages_are_present(long_gt, seed: int) -> None:
    track = _track(long_gt, seed)
    mp = track.multipath
    jump = np.linalg.norm(track.error_enu_m[:, :2] - track.correlated_enu_m[:, :2], axis=1)
    assert mp.sum() >= 2  # about one event a minute over 7 minutes, some hidden by outages
    assert np.all(jump[mp] > 10.0) and np.all(jump[~mp] < 2.0)  # tens of metres, and only on flagged fixes
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], mp.astype(int), [0]]))))[::2]
    assert np.median(runs) <= LONG.gps.multipath_fixes[1]  # a few fixes each (two events may touch)
    t = track.fixes.timestamps_s
    gaps = np.diff(t)
    assert np.min(gaps) == pytest.approx(1.0)  # 1 Hz receiver
    assert (gaps > 2.5).sum() >= 3 and gaps.max() > 10.0  # outages of seconds to tens of seconds
    missing = 1.0 - len(t) / (LONG.duration_s * LONG.gps.rate_hz)
    assert 0.04 < missing < 0.35  # about 15 % of the time


def test_multipath_is_off_by_default_and_adds_no_random_draws() -> None:
    t = np.arange(0, 120, 0.1)
    pos = np.stack([t, 0.3 * t, np.ones_like(t)], 1)
    plain = GpsParams()
    assert plain.multipath_per_min == 0
    a = simulate_gps(t, pos, plain, np.random.default_rng(5))
    track = simulate_gps_track(t, pos, plain, np.random.default_rng(5))
    assert not track.multipath.any()
    for name in ("timestamps_s", "latitude_deg", "longitude_deg", "altitude_m", "horizontal_accuracy_m"):
        assert np.array_equal(getattr(a, name), getattr(track.fixes, name))
    # with multipath on, the fixes it does not touch are the same fixes as without it
    on = simulate_gps_track(t, pos, plain.model_copy(update={"multipath_per_min": 6.0}), np.random.default_rng(5))
    assert on.multipath.any()
    assert np.array_equal(on.fixes.latitude_deg[~on.multipath], a.latitude_deg[~on.multipath])


def test_generated_sequence_flags_the_multipath_fixes(tmp_path: Path) -> None:
    params = make_params("trail_long", frames=40, fps=1.0, camera={"width": 96, "height": 64},
                         motion={"length_m": 20.0, "return_leg": False},
                         gps={"multipath_per_min": 8.0, "dropout_fraction": 0.1, "dropout_mean_s": 3.0})
    out = generate(params, tmp_path / "seq")
    seq = read_canonical(out)
    with (out / GPS_ERRORS).open() as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == GPS_ERRORS_HEADER
    rows = rows[1:]
    gps = seq.gps
    assert gps is not None and len(rows) == len(gps)
    assert np.allclose([float(r[0]) for r in rows], gps.timestamps_s)
    flags = np.array([int(r[4]) for r in rows], bool)
    assert flags.any() and not flags.all()
    # the flagged fixes really are the far-off ones: error recomputed from gps.csv and the ground truth
    e, n, _u = pymap3d.geodetic2enu(gps.latitude_deg, gps.longitude_deg, gps.altitude_m,
                                   params.gps.origin_lat_deg, params.gps.origin_lon_deg, params.gps.origin_alt_m)
    gt = seq.ground_truth
    truth = np.stack([np.interp(gps.timestamps_s, gt.timestamps_s, gt.positions[:, k]) for k in range(2)], 1)
    err = np.hypot(e - truth[:, 0], n - truth[:, 1])
    stored = np.array([[float(r[1]), float(r[2])] for r in rows])
    assert np.allclose(np.hypot(*stored.T), err, atol=1e-3)
    assert np.median(err[flags]) > 10.0 > np.median(err[~flags])
