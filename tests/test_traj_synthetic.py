"""Pure math on generated trajectories with a known Sim(3), noise and scale drift."""

from __future__ import annotations

import numpy as np
import pytest
from _traj_fixtures import TRUE_SIM3, monocular_estimate, trail
from scipy.spatial.transform import Rotation

from harness.errors import TrajectoryError
from harness.traj.align import Sim3, align, align_posyaw, umeyama
from harness.traj.api import evaluate_scale_drift, evaluate_trajectory
from harness.traj.metrics import rpe_pairs, stats
from harness.traj.scale_drift import scale_drift
from harness.traj.sync import associate, interpolate
from harness.types.timestamps import matching_time_indices
from harness.types.trajectory import Trajectory


@pytest.fixture(scope="module")
def ref() -> Trajectory:
    return trail()


def test_sim3_recovers_scale_rotation_translation_without_noise(ref: Trajectory) -> None:
    est = monocular_estimate(ref)
    ev = evaluate_trajectory(ref, est, "sim3")
    assert ev.alignment.scale == pytest.approx(0.37, rel=1e-10)
    assert np.allclose(ev.alignment.rotation, TRUE_SIM3.rotation, atol=1e-10)
    assert np.allclose(ev.alignment.translation, TRUE_SIM3.translation, atol=1e-8)
    assert ev.ape.rmse < 1e-9 and ev.rpe.rmse < 1e-9 and ev.ape_rotation_deg.max < 1e-6


def test_sim3_with_noise_within_tolerance(ref: Trajectory) -> None:
    """Noise 5 cm (reference metres) on 6000 poses: scale within 1e-4 relative, APE RMSE = noise within 5 %."""
    noise = 0.05
    ev = evaluate_trajectory(ref, monocular_estimate(ref, noise_m=noise), "sim3")
    assert ev.alignment.scale == pytest.approx(0.37, rel=1e-4)
    angle = Rotation.from_matrix(ev.alignment.rotation.T @ TRUE_SIM3.rotation).magnitude()
    assert np.rad2deg(angle) < 0.01
    assert ev.ape.rmse == pytest.approx(noise * np.sqrt(3), rel=0.05)
    se3 = evaluate_trajectory(ref, monocular_estimate(ref, noise_m=noise), "se3")
    assert se3.ape.rmse > 50 * ev.ape.rmse  # without scale the monocular estimate cannot be aligned


def test_scale_drift_2pct_per_100m_recovered(ref: Trajectory) -> None:
    """Injected: est->ref scale grows 2 %/100 m over 600 m; recovered drift within +-0.1 %/100 m with 5 cm noise,
    and the per-window scale follows 0.37 * 1.02^(d/100) within 1 %."""
    est = monocular_estimate(ref, noise_m=0.05, drift_pct_per_100m=2.0)
    d = evaluate_scale_drift(ref, est, window_m=50.0)
    assert d.drift_pct_per_100m == pytest.approx(2.0, abs=0.1)
    assert d.drift_pct_per_100m_low <= d.drift_pct_per_100m <= d.drift_pct_per_100m_high
    expected = 0.37 * 1.02 ** (d.window_center_m / 100.0)
    good = np.isfinite(d.scale)
    assert good.sum() >= 20
    assert np.allclose(d.scale[good], expected[good], rtol=0.01)
    span = d.window_center_m[good][-1] - d.window_center_m[good][0]
    assert d.ratio_last_first == pytest.approx(1.02 ** (span / 100.0), rel=0.02)


def test_no_drift_gives_zero_drift(ref: Trajectory) -> None:
    d = evaluate_scale_drift(ref, monocular_estimate(ref, noise_m=0.05), window_m=50.0, stride_m=10.0)
    assert abs(d.drift_pct_per_100m) < 0.1
    assert np.nanmax(np.abs(d.scale / 0.37 - 1)) < 0.01
    assert np.allclose(np.diff(d.window_start_m), 10.0)


def test_scale_drift_batched_windows_match_per_window_umeyama(ref: Trajectory) -> None:
    est = monocular_estimate(ref, noise_m=0.05, drift_pct_per_100m=-3.0)
    d = scale_drift(ref.positions, est.positions, 50.0, 25.0)
    dist = ref.distances_m()
    for k in (0, 5, len(d.window_start_m) - 1):
        m = (dist >= d.window_start_m[k]) & (dist <= d.window_start_m[k] + 50.0)
        _, _, c = umeyama(est.positions[m], ref.positions[m], True)
        assert d.scale[k] == pytest.approx(c, rel=1e-9)


def test_scale_drift_window_longer_than_path(ref: Trajectory) -> None:
    with pytest.raises(TrajectoryError, match="window_m"):
        scale_drift(ref.positions[:100], ref.positions[:100], window_m=50.0)


def test_posyaw_recovers_yaw_and_translation(ref: Trajectory) -> None:
    tf = Sim3(Rotation.from_euler("z", 37.0, degrees=True).as_matrix(), np.array([3.0, -2.0, 1.0]), 1.0)
    est = Sim3(tf.rotation.T, -tf.rotation.T @ tf.translation, 1.0).apply(ref)
    got = align(ref, est, "posyaw")
    assert np.allclose(got.rotation, tf.rotation, atol=1e-10) and np.allclose(got.translation, tf.translation)
    scaled = align_posyaw(ref, Sim3(np.eye(3), np.zeros(3), 2.5).apply(est), with_scale=True)
    assert scaled.scale == pytest.approx(0.4, rel=1e-10)


def test_align_first_n_and_origin(ref: Trajectory) -> None:
    est = monocular_estimate(ref, drift_pct_per_100m=5.0)
    first = align(ref, est, "sim3", n_first=200)
    # the first 200 poses (~20 m) see the initial scale only
    assert first.scale == pytest.approx(0.37 * 1.05 ** 0.1, rel=3e-3)
    full = align(ref, est, "sim3")
    assert full.scale > first.scale * 1.05
    o = align(ref, monocular_estimate(ref), "origin")
    moved = o.apply(monocular_estimate(ref))
    assert np.allclose(moved.positions[0], ref.positions[0]) and np.allclose(
        Rotation.from_quat(moved.quat_xyzw[0]).as_matrix(), Rotation.from_quat(ref.quat_xyzw[0]).as_matrix())


def test_association_nearest_and_tolerance() -> None:
    ref_t = np.arange(0.0, 10.0, 0.1)
    est_t = np.array([0.004, 0.106, 0.2, 0.349, 5.0, 20.0])
    i_s, i_l = matching_time_indices(est_t, ref_t, 0.01)
    assert i_s.tolist() == [0, 1, 2, 4] and i_l.tolist() == [0, 1, 2, 50]
    # tie: equal distance to two neighbours -> the earlier one, as evo
    i_s, i_l = matching_time_indices(np.array([0.15]), np.array([0.1, 0.2]), 0.06)
    assert i_l.tolist() == [0]


def test_association_offset_and_shorter_side() -> None:
    pos = np.zeros((50, 3))
    q = np.tile([0, 0, 0, 1.0], (50, 1))
    ref = Trajectory(np.arange(50) * 0.1, pos, q)
    est = Trajectory(np.arange(10) * 0.5 + 100.0, pos[:10], q[:10])
    with pytest.raises(TrajectoryError, match="t-max-diff"):
        associate(ref, est)
    a = associate(ref, est, t_offset_s=-100.0)
    assert a.ref_index.tolist() == [0, 5, 10, 15, 20, 25, 30, 35, 40, 45]
    assert a.est_index.tolist() == list(range(10))


def test_interpolation_linear_and_slerp() -> None:
    rot = Rotation.from_euler("z", [[0.0], [90.0]], degrees=True)
    ref = Trajectory(np.array([0.0, 1.0]), np.array([[0, 0, 0], [2.0, 4.0, 6.0]]), rot.as_quat())
    out, ok = interpolate(ref, np.array([-1.0, 0.25, 0.5, 1.0, 2.0]))
    assert ok.tolist() == [False, True, True, True, False]
    assert np.allclose(out.positions, [[0.5, 1, 1.5], [1, 2, 3], [2, 4, 6]])
    assert np.allclose(out.rotations().as_euler("xyz", degrees=True)[:, 2], [22.5, 45.0, 90.0])
    gap, ok = interpolate(ref, np.array([0.5]), max_gap_s=0.5)
    assert len(gap) == 0 and not ok[0]


def test_rpe_pairs_rules() -> None:
    p = np.column_stack((np.arange(11.0), np.zeros(11), np.zeros(11)))
    t = Trajectory(np.arange(11.0), p, np.tile([0, 0, 0, 1.0], (11, 1)))
    i, j = rpe_pairs(t, 3, "frames")
    assert list(zip(i, j)) == [(0, 3), (3, 6), (6, 9)]
    i, j = rpe_pairs(t, 3, "frames", all_pairs=True)
    assert len(i) == 8 and (j - i == 3).all()
    i, j = rpe_pairs(t, 2.5, "m")
    assert list(zip(i, j)) == [(0, 3), (3, 6), (6, 9)]
    i, j = rpe_pairs(t, 2.0, "m", all_pairs=True)
    assert (j - i == 2).all() and len(i) == 9
    with pytest.raises(TrajectoryError, match="smaller --delta"):
        rpe_pairs(t, 50, "frames")


def test_stats_population_std() -> None:
    s = stats(np.array([1.0, 2.0, 3.0, 4.0]))
    assert s.rmse == pytest.approx(np.sqrt(7.5)) and s.std == pytest.approx(np.sqrt(1.25))
    assert (s.mean, s.median, s.min, s.max, s.sse) == (2.5, 2.5, 1.0, 4.0, 30.0)


def test_umeyama_degenerate_is_an_error() -> None:
    x = np.column_stack((np.arange(10.0), np.zeros(10), np.zeros(10)))
    with pytest.raises(TrajectoryError, match="degenerate"):
        umeyama(np.zeros((10, 3)), x, True)


def test_functions_do_not_mutate(ref: Trajectory) -> None:
    est = monocular_estimate(ref)
    before = est.positions.copy()
    evaluate_trajectory(ref, est, "sim3")
    assert np.array_equal(est.positions, before)
    with pytest.raises(ValueError):
        est.positions[0, 0] = 1.0


def test_interpolated_reference_for_low_rate_ground_truth(ref: Trajectory) -> None:
    """A 1 Hz reference (every 10th pose) sampled at the 10 Hz estimate's times still recovers the Sim(3)."""
    low = ref.subset(slice(0, None, 10))
    est = monocular_estimate(ref)
    nearest = evaluate_trajectory(low, est, "sim3")
    assert nearest.n_matched == len(low)
    interp = evaluate_trajectory(low, est, "sim3", interpolate_ref=True)
    assert interp.n_matched > 9 * len(low)
    assert interp.alignment.scale == pytest.approx(0.37, rel=1e-3)
    assert interp.ape.rmse < 0.1  # linear interpolation of a smooth trail between 1 Hz samples


def test_quaternion_slerp_matches_scipy() -> None:
    from scipy.spatial.transform import Slerp

    from harness.traj import quat

    a, b = Rotation.random(50, random_state=1), Rotation.random(50, random_state=2)
    f = np.random.default_rng(0).uniform(0, 1, 50)
    ours = Rotation.from_quat(quat.slerp(a.as_quat(), -b.as_quat(), f))  # sign of q must not matter
    want = Rotation.concatenate([Slerp([0, 1], Rotation.concatenate([a[k], b[k]]))([f[k]])[0] for k in range(50)])
    assert (ours.inv() * want).magnitude().max() < 1e-12


def test_path_pairs_match_evo_filters_with_stationary_poses() -> None:
    """Random walks with repeated (stationary) poses: pair indices identical to evo's filter_pairs_by_path."""
    filters = pytest.importorskip("evo.core.filters")
    rng = np.random.default_rng(7)
    for trial in range(20):
        steps = rng.exponential(0.3, (300, 3)) * (rng.uniform(size=(300, 1)) > 0.3)  # ~30 % zero steps
        p = np.cumsum(steps, axis=0)
        traj = Trajectory(np.arange(300.0), p, np.tile([0, 0, 0, 1.0], (300, 1)))
        poses = list(traj.matrices())
        for delta, all_pairs in ((1.0, False), (2.5, True), (0.7, True)):
            want = filters.filter_pairs_by_path(poses, delta, delta * 0.1, all_pairs)
            i, j = rpe_pairs(traj, delta, "m", all_pairs=all_pairs)
            assert list(zip(i.tolist(), j.tolist())) == want, (trial, delta, all_pairs)


def test_matching_indices_match_evo_on_jittered_stamps() -> None:
    sync = pytest.importorskip("evo.core.sync")
    rng = np.random.default_rng(11)
    for _ in range(20):
        long = np.sort(np.round(rng.uniform(0, 10, 400), 3))  # rounding makes duplicates and exact ties
        short = np.sort(rng.uniform(-0.5, 10.5, 120))
        offset = float(rng.uniform(-0.02, 0.02))
        want = sync.matching_time_indices(short, long, 0.01, offset)
        got = matching_time_indices(short, long, 0.01, offset)
        assert (got[0].tolist(), got[1].tolist()) == want
