"""The nadir survey flight (preset ``survey``, catalog ``synthetic_survey``): geometry of the motion, what the camera
sees (a textured floor, not trunks), ground-truth consistency of the downward view, and the generated dataset."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from harness.datasets.canonical import read_canonical
from harness.synth import catalog_params, generate, ground_truth, make_params, make_renderer
from harness.synth.render import GROUND


def _tilt_deg(R: np.ndarray) -> np.ndarray:
    """Angle between each camera's optical axis (z) and straight down, degrees."""
    return np.degrees(np.arccos(np.clip(-R[:, 2, 2], -1.0, 1.0)))


def test_catalog_survey_is_a_slow_nadir_flight_in_the_height_band() -> None:
    params = catalog_params("synthetic_survey")
    assert (params.camera.width, params.camera.height) == (640, 480)
    assert params.camera.width % 16 == 0 and params.camera.height % 16 == 0  # LSD-SLAM's requirement
    assert not params.camera.distortion and params.gps.enabled
    assert (params.frames, params.fps) == (300, 15.0)
    gt = ground_truth(params)
    R = gt.matrices()[:, :3, :3]
    assert _tilt_deg(R).max() < 3.0
    z = gt.positions[:, 2]
    assert z.min() > 3.0 and z.max() < 6.5 and np.ptp(z) > 1.0  # gentle height changes within 2-10 m
    step = np.diff(gt.positions, axis=0)
    horiz = np.linalg.norm(step[:, :2], axis=1) * params.fps
    assert horiz.min() > 0.5 and horiz.max() < 1.0  # m/s, parallel to the ground
    assert np.abs(step[:, 2]).max() * params.fps < 0.5  # climb/descent rate, m/s
    rel = Rotation.from_matrix(np.einsum("nji,njk->nik", R[:-1], R[1:])).magnitude()
    assert np.degrees(rel).max() < 1.0  # no fast rotation: under 15 deg/s at 15 Hz
    # the image top points along the direction of travel (scene flows down the image)
    up_world = -R[:-1, :, 1]
    assert np.all(np.einsum("ni,ni->n", up_world[:, :2], step[:, :2]) > 0)


def test_survey_return_leg_stays_nadir_and_comes_back() -> None:
    params = make_params("survey", frames=400, motion={"length_m": 12.0, "return_leg": True,
                                                        "camera_height_m": 9.5})
    gt = ground_truth(params)
    z = gt.positions[:, 2]
    assert z.min() >= 2.0 and z.max() <= 10.0  # clipped to the band even when the mean height is near its top
    assert _tilt_deg(gt.matrices()[:, :3, :3]).max() < 3.0
    assert np.linalg.norm(gt.positions[-1, :2] - gt.positions[0, :2]) < 3.0
    assert gt.path_length_m() > 24.0


@pytest.fixture(scope="module")
def survey_pair() -> tuple:
    params = make_params("survey", frames=60, lighting=0.0, wind=0.0, noise=0.0, blur=0.0,
                         camera={"width": 320, "height": 240}, motion={"length_m": 3.0})
    r = make_renderer(params)
    a, b = r.render(20, with_depth=True), r.render(26, with_depth=True)
    Ta, Tb = r.world.motion.poses_world_from_cam(np.array([20, 26]) / params.fps)
    return r.cam.K, a, b, Ta, Tb


def test_survey_sees_a_richly_textured_floor(survey_pair: tuple) -> None:
    _K, a, b, _Ta, _Tb = survey_pair
    for out in (a, b):
        assert (out.kind == GROUND).mean() > 0.8  # trunks and plants at most at the edges, never filling the view
        img = out.image
        assert 40 < img.mean() < 200 and (img >= 250).mean() < 0.05 and (img <= 5).mean() < 0.05
        keypoints = cv2.ORB_create(1000).detect(img, None)
        assert len(keypoints) > 800  # texture everywhere: ORB finds its quota at 320x240
        # corners everywhere, shade included: FAST at ORB-SLAM's fallback threshold (7) in each 80x60 cell
        cells = np.zeros((4, 4), int)
        for k in cv2.FastFeatureDetector_create(threshold=7).detect(img, None):
            cells[min(3, int(k.pt[1] / 60)), min(3, int(k.pt[0] / 80))] += 1
        assert cells.min() > 100, cells


def test_survey_ground_truth_reprojects_the_floor(survey_pair: tuple) -> None:
    K, a, b, Ta, Tb = survey_pair
    H, W = a.depth.shape
    ys, xs = np.mgrid[0:H:2, 0:W:2]
    z = a.depth[ys, xs].ravel()
    pc = np.stack([(xs.ravel() - K[0, 2]) / K[0, 0] * z, (ys.ravel() - K[1, 2]) / K[1, 1] * z, z], 1)
    pb = (pc @ Ta[:3, :3].T + Ta[:3, 3] - Tb[:3, 3]) @ Tb[:3, :3]
    u = K[0, 0] * pb[:, 0] / pb[:, 2] + K[0, 2]
    v = K[1, 1] * pb[:, 1] / pb[:, 2] + K[1, 2]
    ok = (u > 1) & (u < W - 2) & (v > 1) & (v < H - 2) & (a.kind[ys, xs].ravel() == GROUND)
    src = a.image[ys, xs].ravel()[ok].astype(np.float64)
    warped = cv2.remap(b.image.astype(np.float32), u[ok].astype(np.float32).reshape(1, -1),
                       v[ok].astype(np.float32).reshape(1, -1), cv2.INTER_LINEAR).ravel()
    corr_gt = np.corrcoef(src, warped)[0, 1]
    corr_none = np.corrcoef(a.image.ravel().astype(float), b.image.ravel().astype(float))[0, 1]
    assert corr_gt > 0.9 and corr_gt > corr_none + 0.3, (corr_gt, corr_none)


def test_survey_generates_a_canonical_sequence(tmp_path: Path) -> None:
    params = make_params("survey", frames=8, fps=15.0, camera={"width": 160, "height": 128},
                         motion={"length_m": 0.6}, gps={"rate_hz": 5.0, "dropout_fraction": 0.0})
    seq = read_canonical(generate(params, tmp_path / "survey"))
    assert len(seq) == 8 and seq.calibration.width == 160 and seq.calibration.height == 128
    assert seq.ground_truth is not None and len(seq.ground_truth) == 8
    assert np.all((seq.ground_truth.positions[:, 2] > 2.0) & (seq.ground_truth.positions[:, 2] < 10.0))
    assert seq.gps is not None and len(seq.gps) > 0
    assert next(iter(seq)).image.shape == (128, 160)
