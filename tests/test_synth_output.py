"""Generated sequences: canonical layout, determinism, ground-truth consistency, GPS, distortion, params, catalog."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pymap3d
import pytest
from scipy.spatial.transform import Rotation

from harness.datasets.canonical import read_canonical
from harness.errors import ConfigError, DatasetError
from harness.synth import embedded, ensure_dataset, generate, make_params, make_renderer
from harness.synth.presets import validate_params

TINY = {"frames": 6, "fps": 10.0, "camera": {"width": 160, "height": 120}, "motion": {"length_m": 1.0}}


def _files(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_canonical_output_reads_back(tmp_path: Path) -> None:
    params = make_params("trail", frames=30, fps=10.0, camera={"width": 160, "height": 120},
                         motion={"length_m": 3.0}, gps={"rate_hz": 5.0, "dropout_fraction": 0.0})
    out = generate(params, tmp_path / "seq")
    seq = read_canonical(out)
    assert len(seq) == 30
    assert np.allclose(seq.timestamps_s, np.arange(30) / 10.0)
    assert seq.calibration.width == 160 and seq.calibration.fps == 10.0
    frame = next(iter(seq))
    assert frame.image.shape == (120, 160) and frame.image.dtype == np.uint8
    gt = seq.ground_truth
    assert gt is not None and len(gt) == 30
    assert gt.path_length_m() == pytest.approx(3.0, rel=0.15)
    assert np.all(np.abs(gt.positions[:, 2] - 0.75) < 0.05)  # trail camera height, z up
    man = json.loads((out / "manifest.json").read_text())
    assert validate_params(man["params"]) == params
    assert "z up" in man["world_frame"]
    gps = seq.gps
    assert gps is not None and len(gps) == 15  # 5 Hz over 2.9 s, no dropouts
    e, n, _u = pymap3d.geodetic2enu(gps.latitude_deg, gps.longitude_deg, gps.altitude_m,
                                   params.gps.origin_lat_deg, params.gps.origin_lon_deg, params.gps.origin_alt_m)
    truth = np.stack([np.interp(gps.timestamps_s, gt.timestamps_s, gt.positions[:, k]) for k in range(3)], 1)
    horiz = np.hypot(e - truth[:, 0], n - truth[:, 1])
    assert 0.05 < np.median(horiz) < 15.0  # a few metres of canopy error, not zero, not wild
    assert np.all(gps.horizontal_accuracy_m > 0)


def test_gps_rate_and_dropouts() -> None:
    from harness.synth.gps import simulate_gps
    from harness.synth.presets import GpsParams

    t = np.arange(0, 600, 0.1)
    pos = np.zeros((len(t), 3))
    fixes = simulate_gps(t, pos, GpsParams(rate_hz=1.0, dropout_fraction=0.2, dropout_mean_s=5.0),
                         np.random.default_rng(1))
    kept = len(fixes) / 600.0
    assert 0.6 < kept < 0.95  # about 20 % of the fixes missing
    assert np.max(np.diff(fixes.timestamps_s)) > 3.0  # real outages, not scattered single drops
    assert np.min(np.diff(fixes.timestamps_s)) == pytest.approx(1.0)


def test_same_seed_same_bytes_and_workers_do_not_matter(tmp_path: Path) -> None:
    params = make_params("forest", **TINY)
    a = _files(generate(params, tmp_path / "1" / "seq"))
    b = _files(generate(params, tmp_path / "2" / "seq", workers=2))
    assert a == b
    c = _files(generate(make_params("forest", seed=1, **TINY), tmp_path / "3" / "seq"))
    assert c["images/000003.png"] != a["images/000003.png"]


def test_refuses_to_overwrite_and_leaves_no_temporary(tmp_path: Path) -> None:
    out = tmp_path / "seq"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(DatasetError, match="not empty"):
        generate(make_params("trail", **TINY), out)
    assert (out / "keep.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["seq"]


@pytest.fixture(scope="module")
def still_pair() -> tuple:
    params = make_params("trail", frames=60, lighting=0.0, wind=0.0, noise=0.0, blur=0.0, motion={"length_m": 4.0})
    r = make_renderer(params)
    a, b = r.render(20, with_depth=True), r.render(24, with_depth=True)
    Ta, Tb = r.world.motion.poses_world_from_cam(np.array([20, 24]) / params.fps)
    return r.cam.K, a, b, Ta, Tb


def test_ground_truth_reprojects_the_rendered_surfaces(still_pair: tuple) -> None:
    K, a, b, Ta, Tb = still_pair
    H, W = a.depth.shape
    ys, xs = np.mgrid[0:H:3, 0:W:3]
    z = a.depth[ys, xs].ravel()
    pc = np.stack([(xs.ravel() - K[0, 2]) / K[0, 0] * z, (ys.ravel() - K[1, 2]) / K[1, 1] * z, z], 1)
    pw = pc @ Ta[:3, :3].T + Ta[:3, 3]
    pb = (pw - Tb[:3, 3]) @ Tb[:3, :3]
    u = K[0, 0] * pb[:, 0] / pb[:, 2] + K[0, 2]
    v = K[1, 1] * pb[:, 1] / pb[:, 2] + K[1, 2]
    ok = (pb[:, 2] > 0.1) & (u > 1) & (u < W - 2) & (v > 1) & (v < H - 2) & (a.kind[ys, xs].ravel() > 0)
    src = a.image[ys, xs].ravel()[ok].astype(np.float64)
    warped = cv2.remap(b.image.astype(np.float32), u[ok].astype(np.float32).reshape(1, -1),
                       v[ok].astype(np.float32).reshape(1, -1), cv2.INTER_LINEAR).ravel()
    corr_gt = np.corrcoef(src, warped)[0, 1]
    corr_none = np.corrcoef(a.image.ravel().astype(float), b.image.ravel().astype(float))[0, 1]
    assert corr_gt > 0.9 and corr_gt > corr_none + 0.3, (corr_gt, corr_none)


def test_essential_matrix_rotation_agrees_with_ground_truth(still_pair: tuple) -> None:
    K, a, b, Ta, Tb = still_pair
    orb = cv2.ORB_create(2000)
    ka, da = orb.detectAndCompute(a.image, None)
    kb, db = orb.detectAndCompute(b.image, None)
    matches = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(da, db)
    pa = np.float32([ka[m.queryIdx].pt for m in matches])
    pb = np.float32([kb[m.trainIdx].pt for m in matches])
    E, mask = cv2.findEssentialMat(pa, pb, K, cv2.RANSAC, 0.999, 0.5)
    _, R, t, _ = cv2.recoverPose(E, pa, pb, K, mask=mask)
    R_gt = Tb[:3, :3].T @ Ta[:3, :3]  # camera b from camera a
    t_gt = Tb[:3, :3].T @ (Ta[:3, 3] - Tb[:3, 3])
    assert np.degrees(Rotation.from_matrix(R @ R_gt.T).magnitude()) < 0.5
    cos = float(t.ravel() @ t_gt / np.linalg.norm(t_gt))
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))) < 5.0


def test_distorted_images_undistort_to_the_pinhole_render() -> None:
    base = {"frames": 10, "lighting": 0.0, "wind": 0.0, "noise": 0.0, "blur": 0.0, "motion": {"length_m": 1.0}}
    plain = make_renderer(make_params("trail", **base)).render(3).image
    rd = make_renderer(make_params("trail", camera={"distortion": True}, **base))
    cal = rd.cam.calibration(15.0, "x")
    assert cal.distortion.value == "radtan" and len(cal.distortion_coeffs) == 4
    distorted = rd.render(3).image
    undist = cv2.undistort(distorted, cal.K, cal.opencv_dist())
    c = (slice(120, 360), slice(160, 480))
    corr_und = np.corrcoef(undist[c].ravel().astype(float), plain[c].ravel().astype(float))[0, 1]
    corr_raw = np.corrcoef(distorted[c].ravel().astype(float), plain[c].ravel().astype(float))[0, 1]
    assert corr_und > 0.9 and corr_und > corr_raw, (corr_und, corr_raw)


def test_motion_profiles() -> None:
    from harness.synth.generate import ground_truth

    trail = ground_truth(make_params("trail", frames=150, motion={"length_m": 10.0}))
    drone = ground_truth(make_params("forest", frames=150, motion={"length_m": 10.0}))
    back = ground_truth(make_params("trail", frames=150, motion={"length_m": 10.0, "return_leg": True}))

    def roll_pitch(traj) -> tuple[float, float]:
        R = traj.matrices()[:, :3, :3]
        fwd, right = R[:, :, 2], R[:, :, 0]
        return float(np.degrees(np.abs(np.arcsin(right[:, 2]))).max()), float(np.ptp(np.degrees(np.arcsin(fwd[:, 2]))))

    tr_roll, tr_pitch = roll_pitch(trail)
    dr_roll, dr_pitch = roll_pitch(drone)
    assert tr_roll < 2.0 and tr_pitch < 3.0
    assert dr_roll > 5.0 and dr_pitch > 5.0
    assert trail.path_length_m() == pytest.approx(10.0, rel=0.05)
    # the return leg ends near the start (loop-closure opportunity)
    assert np.linalg.norm(back.positions[-1, :2] - back.positions[0, :2]) < 2.0
    assert back.path_length_m() > 19.0


def test_bad_parameters_name_the_field() -> None:
    with pytest.raises(ConfigError, match="preset"):
        make_params("jungle")
    with pytest.raises(ConfigError, match="lighting"):
        make_params("trail", lighting=1.5)
    with pytest.raises(ConfigError, match="scene.colour"):
        make_params("trail", scene={"colour": True})


def test_ensure_dataset_generates_once_then_reuses(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(embedded._CATALOG, "synthetic_trail", ("trail", TINY))
    path = ensure_dataset("synthetic_trail", tmp_path, progress=False, workers=1)
    assert path == tmp_path / "synthetic_trail" and (path / "times.txt").is_file()
    stamp = (path / "images" / "000000.png").stat().st_mtime_ns
    assert ensure_dataset("synthetic_trail", tmp_path, progress=False) == path
    assert (path / "images" / "000000.png").stat().st_mtime_ns == stamp
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]
    with pytest.raises(DatasetError, match="synthetic_forest_calm"):
        ensure_dataset("synthetic_jungle", tmp_path)


def test_cli_synth_writes_a_sequence(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from harness.cli.main import app

    out = tmp_path / "cli"
    res = CliRunner().invoke(app, ["synth", "--preset", "forest_calm", "--frames", "4", "--fps", "10", "--size",
                                   "96x72", "--seed", "3", "--length-m", "1", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "wrote 4 frames 96x72" in res.output
    assert len(list((out / "images").glob("*.png"))) == 4
    man = json.loads((out / "manifest.json").read_text())
    assert man["params"]["seed"] == 3 and man["params"]["preset"] == "forest_calm"
