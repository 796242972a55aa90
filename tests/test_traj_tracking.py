"""Tracking statistics, per-segment Sim(3) ATE with coverage, and score_run on a run with a loss, a reset and a
relocalisation."""

from __future__ import annotations

import numpy as np
import pytest
from _traj_fixtures import monocular_estimate, trail
from scipy.spatial.transform import Rotation

from harness.traj.align import Sim3
from harness.traj.gps import EnuOrigin, from_enu
from harness.traj.run_score import score_run
from harness.traj.tracking import tracking_stats
from harness.types.gps import GpsFixes

# 100 frames: 0-9 not initialised, 10-49 segment 0, 50-59 lost, 60-79 segment 1 (reset), 80-84 lost,
# 85-99 segment 1 again (relocalised in the same map)
VALID = np.zeros(100, dtype=bool)
VALID[10:50] = VALID[60:80] = VALID[85:100] = True
SEGMENT = np.where(np.arange(100) < 55, 0, 1)


def test_tracking_stats_definitions() -> None:
    s = tracking_stats(VALID, SEGMENT)
    assert (s.n_frames, s.n_tracked, s.init_frame) == (100, 75, 10)
    assert s.tracked_fraction == 0.75
    assert s.longest_tracked_run == 40 and s.longest_tracked_fraction == 0.4
    assert (s.n_losses, s.n_reinits, s.n_relocalisations, s.n_segments) == (2, 1, 1, 2)


def test_tracking_stats_edge_cases() -> None:
    none = tracking_stats(np.zeros(5, dtype=bool))
    assert none.n_tracked == 0 and none.init_frame is None and none.tracked_fraction == 0.0
    # lost at the end counts as a loss; a reset without a gap counts as a loss and a re-initialisation
    s = tracking_stats(np.array([1, 1, 1, 1, 0, 0], dtype=bool), np.array([0, 0, 1, 1, 1, 1]))
    assert (s.n_losses, s.n_reinits, s.longest_tracked_run) == (2, 1, 2)
    assert tracking_stats(np.ones(7, dtype=bool)).n_losses == 0


def _run_arrays(ref, seg_sim3: dict[int, Sim3]):
    """Per-frame arrays of a monocular run on ``ref`` (100 frames) with a different Sim(3) (and so scale) per
    segment, invalid frames NaN."""
    pos = np.full((100, 3), np.nan)
    quat = np.full((100, 4), np.nan)
    for sid, tf in seg_sim3.items():
        m = VALID & (sid == SEGMENT)
        e = monocular_estimate(ref, tf, noise_m=0.001, seed=sid)
        pos[m], quat[m] = e.positions[m], e.quat_xyzw[m]
    return pos, quat


@pytest.fixture(scope="module")
def ref():
    return trail(100, length_m=80.0, rate_hz=10.0)


def test_per_segment_alignment_and_coverage(ref) -> None:
    tf0 = Sim3(Rotation.from_euler("z", 30, degrees=True).as_matrix(), np.array([1.0, 2.0, 0.0]), 0.37)
    tf1 = Sim3(Rotation.from_euler("y", -50, degrees=True).as_matrix(), np.array([-5.0, 0.0, 3.0]), 2.1)
    pos, quat = _run_arrays(ref, {0: tf0, 1: tf1})
    score = score_run(ref.timestamps_s, None, None, SEGMENT, pos, quat, ground_truth=ref)
    assert score.tracking.tracked_fraction == 0.75
    assert score.ate_sim3_rmse is not None and score.ate_sim3_rmse < 0.005  # 1 mm noise, each segment aligned
    assert score.ate_coverage == 0.75 and score.ate.n_matched == 75
    scales = [s.alignment.scale for s in score.ate.segments]
    assert scales == [pytest.approx(0.37, rel=1e-3), pytest.approx(2.1, rel=1e-3)]
    # aligning the whole run with one Sim(3) is wrong after a reset: the same data as one segment scores far worse
    one = score_run(ref.timestamps_s, VALID, None, None, pos, quat, ground_truth=ref)
    assert one.ate_sim3_rmse > 100 * score.ate_sim3_rmse
    m = score.to_metrics()
    assert m["n_reinits"] == 1 and m["ate_coverage"] == 0.75 and m["ate_n_segments_aligned"] == 2
    assert m["init_frame"] == 10 and m["longest_tracked_fraction"] == 0.4


def test_lost_system_cannot_win_on_ate(ref) -> None:
    """A system tracking only 4 frames gets ATE over a 3-pose segment but coverage 0.04 (evo #673)."""
    valid = np.zeros(100, dtype=bool)
    valid[20:24] = True
    pos, quat = _run_arrays(ref, {0: Sim3(np.eye(3), np.zeros(3), 0.5)})
    pos[~valid] = np.nan
    quat[~valid] = np.nan
    s = score_run(ref.timestamps_s, valid, None, np.zeros(100, int), pos, quat, ground_truth=ref)
    assert s.ate_coverage == 0.04 and s.tracking.tracked_fraction == 0.04


def test_score_run_never_raises_on_failed_systems(ref) -> None:
    nan = np.full((100, 3), np.nan)
    s = score_run(ref.timestamps_s, None, None, None, nan, np.full((100, 4), np.nan), ground_truth=ref)
    assert s.tracking.n_tracked == 0 and s.ate_sim3_rmse is None and s.ate_coverage == 0.0
    # two tracked frames: too few to align, reported, not raised
    pos, quat = _run_arrays(ref, {0: Sim3()})
    v = np.zeros(100, bool)
    v[30:32] = True
    s = score_run(ref.timestamps_s, v, None, None, pos, quat, ground_truth=ref)
    assert s.ate_sim3_rmse is None and any("fewer than 3" in n for n in s.notes)


def test_score_run_with_gps_scale_drift() -> None:
    ref = trail(3000, length_m=300.0, rate_hz=10.0)
    rng = np.random.default_rng(5)
    g = ref.subset(slice(0, None, 2))
    lat, lon, alt = from_enu(g.positions + rng.normal(0, 0.5, g.positions.shape), EnuOrigin(60.0, 24.0, 50.0))
    gps = GpsFixes(g.timestamps_s, lat, lon, alt, np.full(len(g), 0.5))
    est = monocular_estimate(ref, noise_m=0.01, drift_pct_per_100m=2.0)
    s = score_run(est.timestamps_s, None, None, None, est.positions, est.quat_xyzw, gps=gps)
    assert s.scale_drift_source == "gps"
    assert s.scale_drift_pct_per_100m == pytest.approx(2.0, abs=0.4)
    assert s.gps_error_floor_m == pytest.approx(0.5) and s.gps_ape_sim3_rmse is not None
    assert s.ate_sim3_rmse is None  # no 6-DoF ground truth


def test_score_frames_from_driver_csv(tmp_path, ref) -> None:
    from harness.formats.driver_frames import read_frames_table, write_frames_table
    from harness.traj.run_score import score_frames
    from harness.types.frames import FrameTable

    tf0 = Sim3(np.eye(3), np.zeros(3), 0.37)
    tf1 = Sim3(np.eye(3), np.array([5.0, 0, 0]), 1.5)
    pos, quat = _run_arrays(ref, {0: tf0, 1: tf1})
    state = np.where(VALID, "ok", "lost").astype(object)
    state[:10] = "not_initialised"
    write_frames_table(tmp_path / "driver_frames.csv",
                       FrameTable(np.arange(100), ref.timestamps_s, state, SEGMENT, pos, quat))
    s = score_frames(read_frames_table(tmp_path / "driver_frames.csv"), ground_truth=ref)
    assert s.tracking.n_tracked == 75 and s.tracking.n_reinits == 1 and s.ate_coverage == 0.75
    assert s.ate_sim3_rmse < 0.005


def test_score_run_reports_no_scale_drift_on_a_few_metres() -> None:
    """A drift per 100 m from a 10 m trajectory would be an extrapolation of 10x: none is reported, a note says
    why, and 30 m of the same trajectory gets one."""
    for length_m, reported in ((10.0, False), (30.0, True)):
        ref = trail(int(length_m * 10), length_m=length_m, rate_hz=10.0)
        est = monocular_estimate(ref, noise_m=0.002, drift_pct_per_100m=2.0)
        s = score_run(est.timestamps_s, None, None, None, est.positions, est.quat_xyzw, ground_truth=ref)
        assert (s.scale_drift_pct_per_100m is not None) is reported, (length_m, s.notes)
        assert any("a drift per 100 m needs" in n for n in s.notes) is not reported
