"""The real trajectory pairs give evo's published figures, and the same numbers as evo's API in the same run."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from harness.formats.euroc import read_euroc_csv
from harness.formats.kitti import read_kitti
from harness.formats.tum import read_tum
from harness.traj.api import evaluate_trajectory

STATS = ("rmse", "mean", "median", "std", "min", "max", "sse")


@pytest.fixture(scope="module")
def tdir(shared_dir: Path) -> Path:
    return shared_dir / "data" / "trajectories"


@pytest.mark.parametrize(
    "align, metric, expected",
    [("se3", "ape", 0.008119), ("sim3", "ape", 0.006123), ("none", "rpe", 0.003490)],
)
def test_published_fr2_desk_figures(tdir: Path, align: str, metric: str, expected: float) -> None:
    ev = evaluate_trajectory(read_tum(tdir / "fr2_desk_groundtruth.txt", allow_duplicates=True), read_tum(tdir / "fr2_desk_ORB.txt", allow_duplicates=True), align)
    got = getattr(ev, metric).rmse
    # published figures are rounded to 6 decimals: agree to 1e-6 m
    assert abs(got - expected) <= 0.5e-6 + 1e-12, got
    assert ev.n_matched == 2174


def _evo():
    pytest.importorskip("evo")
    import evo.main_ape as ma
    import evo.main_rpe as mr
    from evo.core import metrics, sync
    from evo.core.units import Unit
    from evo.tools import file_interface as fi

    return metrics, sync, Unit, fi, ma, mr


def _evo_results(ref, est, align: str, delta: float, unit: str, all_pairs: bool):
    metrics, sync, Unit, _fi, ma, mr = _evo()
    a, b = sync.associate_trajectories(ref, est, max_diff=0.01)
    kw = {"align": align in ("se3", "sim3"), "correct_scale": align == "sim3", "align_origin": align == "origin"}
    u = Unit.frames if unit == "frames" else Unit.meters
    out = {}
    for key, rel, fn in (("ape", metrics.PoseRelation.translation_part, "ape"),
                         ("ape_rot", metrics.PoseRelation.rotation_angle_deg, "ape"),
                         ("rpe", metrics.PoseRelation.translation_part, "rpe"),
                         ("rpe_rot", metrics.PoseRelation.rotation_angle_deg, "rpe")):
        if fn == "ape":
            res = ma.ape(copy.deepcopy(a), copy.deepcopy(b), rel, **kw)
        else:
            res = mr.rpe(copy.deepcopy(a), copy.deepcopy(b), rel, delta=delta, delta_unit=u, all_pairs=all_pairs, **kw)
        out[key] = res
    return out


def _compare(ev, evo_res, atol: float, rtol: float) -> None:
    for key, ours in (("ape", ev.ape), ("ape_rot", ev.ape_rotation_deg), ("rpe", ev.rpe),
                      ("rpe_rot", ev.rpe_rotation_deg)):
        for s in STATS:
            want = float(evo_res[key].stats[s])
            got = getattr(ours, s)
            assert abs(got - want) <= atol + rtol * abs(want), (key, s, got, want)
    assert ev.n_rpe_pairs == len(evo_res["rpe"].np_arrays["error_array"])


TUM_CASES = [
    ("fr2_desk_ORB.txt", "sim3", 1, "frames", False),
    ("fr2_desk_ORB.txt", "se3", 10, "frames", True),
    ("fr2_desk_ORB.txt", "origin", 0.5, "m", True),
    ("fr2_desk_ORB.txt", "none", 1.0, "m", False),
    ("fr2_desk_ORB_kf_mono.txt", "sim3", 0.5, "m", True),
]


@pytest.mark.parametrize("est_name, align, delta, unit, all_pairs", TUM_CASES)
def test_tum_matches_evo_api(tdir: Path, est_name: str, align: str, delta: float, unit: str, all_pairs: bool) -> None:
    _m, _s, _u, fi, _a, _r = _evo()
    ref_path, est_path = tdir / "fr2_desk_groundtruth.txt", tdir / est_name
    evo_res = _evo_results(fi.read_tum_trajectory_file(str(ref_path)), fi.read_tum_trajectory_file(str(est_path)),
                           align, delta, unit, all_pairs)
    ev = evaluate_trajectory(read_tum(ref_path, allow_duplicates=True), read_tum(est_path, allow_duplicates=True), align, delta=delta, delta_unit=unit,
                             all_pairs=all_pairs)
    _compare(ev, evo_res, atol=1e-9, rtol=1e-9)


@pytest.mark.parametrize("align, delta, unit, all_pairs", [("sim3", 1, "frames", False), ("se3", 0.5, "m", True)])
def test_euroc_v102_matches_evo_api(tdir: Path, align: str, delta: float, unit: str, all_pairs: bool) -> None:
    _m, _s, _u, fi, _a, _r = _evo()
    ref_path, est_path = tdir / "V102_groundtruth.csv", tdir / "V102.txt"
    evo_res = _evo_results(fi.read_euroc_csv_trajectory(str(ref_path)), fi.read_tum_trajectory_file(str(est_path)),
                           align, delta, unit, all_pairs)
    ev = evaluate_trajectory(read_euroc_csv(ref_path, allow_duplicates=True), read_tum(est_path, allow_duplicates=True), align, delta=delta, delta_unit=unit,
                             all_pairs=all_pairs)
    _compare(ev, evo_res, atol=1e-9, rtol=1e-9)


@pytest.mark.parametrize("align, delta, unit, all_pairs", [("sim3", 1, "frames", False), ("se3", 100.0, "m", False)])
def test_kitti_00_matches_evo_api(tdir: Path, align: str, delta: float, unit: str, all_pairs: bool) -> None:
    """KITTI files store 7-digit, slightly non-orthonormal rotation matrices: evo keeps them raw, we project onto
    SO(3), so the agreement is relative (5e-5) instead of 1e-9."""
    from evo.core.trajectory import PoseTrajectory3D

    _m, _s, _u, fi, _a, _r = _evo()
    times = tdir / "KITTI_00_gt_times.txt"
    t = np.loadtxt(times)
    ref = PoseTrajectory3D(poses_se3=fi.read_kitti_poses_file(str(tdir / "KITTI_00_gt.txt")).poses_se3, timestamps=t)
    est = PoseTrajectory3D(poses_se3=fi.read_kitti_poses_file(str(tdir / "KITTI_00_ORB.txt")).poses_se3, timestamps=t)
    evo_res = _evo_results(ref, est, align, delta, unit, all_pairs)
    ev = evaluate_trajectory(read_kitti(tdir / "KITTI_00_gt.txt", times), read_kitti(tdir / "KITTI_00_ORB.txt", times),
                             align, delta=delta, delta_unit=unit, all_pairs=all_pairs)
    _compare(ev, evo_res, atol=1e-6, rtol=5e-5)


def test_kitti_relative_errors_orb(tdir: Path) -> None:
    times = tdir / "KITTI_00_gt_times.txt"
    ev = evaluate_trajectory(read_kitti(tdir / "KITTI_00_gt.txt", times), read_kitti(tdir / "KITTI_00_ORB.txt", times),
                             "sim3", kitti=True)
    k = ev.kitti
    assert k is not None and k.n_segments[0] > 300 and all(n > 0 for n in k.n_segments)
    # ORB-SLAM2 stereo-like quality on KITTI 00 after Sim(3): well under 2 % and 1 deg/100 m
    assert 0.1 < k.t_err_pct_mean < 2.0
    assert 0.0 < k.r_err_deg_per_100m_mean < 1.0


def test_cli_json_contract(tdir: Path) -> None:
    from typer.testing import CliRunner

    from harness.cli.main import app
    from harness.errors import TrajectoryError

    res = CliRunner().invoke(app, ["eval", "traj", str(tdir / "fr2_desk_groundtruth.txt"),
                                   str(tdir / "fr2_desk_ORB.txt"), "--align", "se3", "--json"])
    assert isinstance(res.exception, TrajectoryError), res.output  # the ground truth repeats a timestamp
    assert "fr2_desk_groundtruth.txt" in str(res.exception) and "--allow-duplicate-timestamps" in str(res.exception)
    res = CliRunner().invoke(app, ["eval", "traj", str(tdir / "fr2_desk_groundtruth.txt"),
                                   str(tdir / "fr2_desk_ORB.txt"), "--align", "se3", "--json",
                                   "--allow-duplicate-timestamps"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert set(d) == {"n_ref", "n_est", "n_matched", "ape", "rpe", "alignment"}
    assert set(d["ape"]) == set(STATS) and set(d["rpe"]) == set(STATS)
    assert set(d["alignment"]) == {"scale", "rotation", "translation"}
    assert d["n_ref"] == 20957 and d["n_est"] == 2893 and d["n_matched"] == 2174
    assert abs(d["ape"]["rmse"] - 0.008119) <= 0.5e-6 and d["alignment"]["scale"] == 1.0
    assert abs(d["rpe"]["rmse"] - 0.003490) <= 0.5e-6  # RPE is invariant to the SE(3) alignment


def test_cli_no_overlap_error(tdir: Path) -> None:
    from typer.testing import CliRunner

    from harness.cli.main import app
    from harness.errors import TrajectoryError

    res = CliRunner().invoke(app, ["eval", "traj", str(tdir / "fr2_desk_groundtruth.txt"),
                                   str(tdir / "freiburg1_xyz-rgbdslam.txt"), "--json",
                                   "--allow-duplicate-timestamps"])
    assert isinstance(res.exception, TrajectoryError) and res.stdout == ""
    msg = str(res.exception)
    assert "freiburg1_xyz-rgbdslam.txt" in msg and "--t-max-diff" in msg


def test_cli_kitti_with_times_extended(tdir: Path) -> None:
    from typer.testing import CliRunner

    from harness.cli.main import app

    times = str(tdir / "KITTI_00_gt_times.txt")
    res = CliRunner().invoke(app, ["eval", "traj", str(tdir / "KITTI_00_gt.txt"), str(tdir / "KITTI_00_SPTAM.txt"),
                                   "--ref-times", times, "--est-times", times, "--kitti", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["n_matched"] == 4541 and d["align"] == "sim3" and len(d["kitti"]["t_err_pct"]) == 8
    assert set(d["ape_rotation_deg"]) == set(STATS)
