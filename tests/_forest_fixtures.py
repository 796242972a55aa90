"""Writers of the five published forest layouts (ROVER, FoMo, TartanAir, BotanicGarden, FinnForest) from frames,
their times and a world-from-camera ground truth, each with its calibration file format and its ground truth in
the dataset's own frame and units."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from harness.calibration import Calibration
from harness.datasets.tartanair import CAM_FROM_NED
from harness.types.trajectory import Trajectory

MTM7_ORIGIN = np.array([321_456.25, 5_245_678.5, 812.0])  # an EPSG:2949 easting, northing, height near Montmorency
UNIX_T0 = 1_732_203_252.0


def rigid(seed: int, scale_m: float = 0.3) -> np.ndarray:
    """A 4x4 rigid transform with a sizeable rotation (so that applying the wrong one shows)."""
    rng = np.random.default_rng(seed)
    t = np.eye(4)
    t[:3, :3] = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    t[:3, 3] = rng.normal(size=3) * scale_m
    return t


def _grey(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img


def _bgr(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else img


def _cv_matrix(name: str, m: np.ndarray) -> str:
    rows, cols = m.shape
    return f"{name}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [" + \
        ", ".join(repr(float(v)) for v in m.ravel()) + "]\n"


def write_rover(seq: Path, frames: list[np.ndarray], times: np.ndarray, gt: Trajectory, cal: Calibration, *,
                sensors: str = "official", gt_name: str = "groundtruth.txt", gt_rate_hz: float = 4.0) -> Path:
    """A ROVER recording: D435i rgb/ + rgb.txt (pinhole radtan), Pi camera and T265 left/right (equidistant),
    ``calibration/calib_*.yaml``, the total station's positions at ``gt_rate_hz`` in ``gt_name``."""
    names = {"official": ("intelrealsense_D435i", "picam", "intelrealsense_T265"),
             "loaders": ("realsense_D435i", "pi_cam", "realsense_T265")}[sensors]
    cams = {names[0]: [("rgb", "rgb.txt", 0.0)], names[1]: [("rgb", "rgb.txt", 0.004)],
            names[2]: [("cam_left", "cam_left.txt", 0.002), ("cam_right", "cam_right.txt", 0.002)]}
    for sensor, subs in cams.items():
        for sub, listing, offset in subs:
            (seq / sensor / sub).mkdir(parents=True)
            lines = []
            for i, img in enumerate(frames):
                ti = times[i] + offset  # each camera on its own clock
                cv2.imwrite(str(seq / sensor / sub / f"{ti:.6f}.png"), _grey(img) if "cam_" in sub else _bgr(img))
                lines.append(f"{ti:.6f} {sub}/{ti:.6f}.png\n")
            (seq / sensor / listing).write_text("".join(lines))
    k = f"intrinsics: [{cal.fx}, {cal.fy}, {cal.cx}, {cal.cy}]"
    calib = seq.parent / "calibration"
    calib.mkdir(exist_ok=True)
    t_cam_imu = rigid(1, 0.05)
    imu = "[" + ", ".join(repr(float(v)) for v in t_cam_imu.ravel()) + "]"
    (calib / "calib_d435i.yaml").write_text(
        f"Cam_Intrinsics:\n  {k}\n  distortion_coeffs: [1.0e-9, 0.0, 0.0, 0.0]\nIMU-To-Cam: {imu}\n")
    (calib / "calib_picam.yaml").write_text(f"Cam_Intrinsics:\n  {k}\n  distortion_coeffs: [1.0e-9, 0.0, 0.0, 0.0]\n")
    (calib / "calib_t265.yaml").write_text(
        f"CamLeft_Intrinsics:\n  {k}\n  distortion_model: equidistant\n  distortion_coeffs: [1.0e-9, 0.0, 0.0, "
        f"0.0]\nCamRight_Intrinsics:\n  {k}\n  distortion_coeffs: [1.0e-9, 0.0, 0.0, 0.0]\n"
        f"IMU-To-CamLeft: {imu}\nIMU-To-CamRight: {imu}\n")
    t_gt = np.linspace(times[0], times[-1], int((times[-1] - times[0]) * gt_rate_hz) + 1)  # 2-5 Hz, both ends
    p = np.column_stack([np.interp(t_gt, gt.timestamps_s, gt.positions[:, j]) for j in range(3)])
    gt_file = seq / gt_name
    gt_file.parent.mkdir(parents=True, exist_ok=True)
    sep = "," if gt_file.suffix == ".csv" else " "
    head = "timestamp,x,y,z\n" if sep == "," else "# timestamp x y z qx qy qz qw\n"
    gt_file.write_text(head + "".join(sep.join(f"{v:.6f}" for v in (ti, *pi)) + (sep + "0 0 0 1" if sep == " " else "")
                                      + "\n" for ti, pi in zip(t_gt, p, strict=True)))
    return seq


def write_fomo(rec: Path, frames: list[np.ndarray], times: np.ndarray, gt: Trajectory, cal: Calibration, *,
               gt_rate_hz: float = 5.0, origin: np.ndarray = MTM7_ORIGIN) -> Path:
    """A FoMo recording: zedx_left/ and zedx_right/ 4-channel PNGs named by Unix microseconds, calib/*.json
    camera_info, gt.txt with EPSG:2949 positions (identity quaternions) at ``gt_rate_hz``."""
    us = np.round((UNIX_T0 + times - times[0]) * 1e6).astype(np.int64)
    for cam in ("zedx_left", "zedx_right"):
        (rec / cam).mkdir(parents=True)
        for u, img in zip(us, frames, strict=True):
            cv2.imwrite(str(rec / cam / f"{u}.png"), cv2.cvtColor(_bgr(img), cv2.COLOR_BGR2BGRA))
    (rec / "calib").mkdir()
    k = [cal.fx, 0.0, cal.cx, 0.0, cal.fy, cal.cy, 0.0, 0.0, 1.0]
    for cam in ("zedx_left", "zedx_right"):
        (rec / "calib" / f"{cam}.json").write_text(
            '{"distortion_model": "plumb_bob", "d": [0.0, 0.0, 0.0, 0.0, 0.0], "k": [' + ", ".join(map(str, k)) + "]}")
    t_cam = UNIX_T0 + gt.timestamps_s - times[0]
    t_gt = np.linspace(t_cam[0], t_cam[-1], int((t_cam[-1] - t_cam[0]) * gt_rate_hz) + 1)
    p = np.column_stack([np.interp(t_gt, t_cam, gt.positions[:, j]) for j in range(3)]) + origin
    (rec / "gt.txt").write_text("".join(f"{ti:.9f} {x:.4f} {y:.4f} {z:.4f} 0 0 0 1\n"
                                        for ti, (x, y, z) in zip(t_gt, p, strict=True)))
    return rec


def write_tartanair(traj: Path, frames: list[np.ndarray], gt: Trajectory) -> Path:
    """A TartanAir trajectory folder: image_left/NNNNNN_left.png (640x480) and pose_left.txt in NED."""
    (traj / "image_left").mkdir(parents=True)
    for i, img in enumerate(frames):
        cv2.imwrite(str(traj / "image_left" / f"{i:06d}_left.png"), _bgr(img))
    c = np.eye(4)
    c[:3, :3] = CAM_FROM_NED
    ned = Trajectory.from_matrices(gt.timestamps_s, c.T @ gt.matrices() @ c)
    (traj / "pose_left.txt").write_text("".join(" ".join(f"{v:.8e}" for v in (*p, *q)) + "\n"
                                                for p, q in zip(ned.positions, ned.quat_xyzw, strict=True)))
    return traj


def write_botanic_garden(seq: Path, frames: list[np.ndarray], times: np.ndarray, gt: Trajectory,
                         cal: Calibration) -> tuple[Path, dict[str, np.ndarray]]:
    """A BotanicGarden sequence: c4a3a4/ and c54d7a/ TIFFs by index, <seq>_time_gray.txt / _time_color.txt,
    calib/ (camodocal intrinsics written for twice the image size, as the full-resolution files are, and
    calib_chain.yaml), ground truth in the VLP16 frame. Returns the folder and the transforms written."""
    for serial, colour in (("c4a3a4", False), ("c54d7a", True)):
        (seq / serial).mkdir(parents=True)
        for i, img in enumerate(frames):
            cv2.imwrite(str(seq / serial / f"{i:06d}.tiff"), _bgr(img) if colour else _grey(img))
    for kind in ("gray", "color"):
        (seq / f"{seq.name}_time_{kind}.txt").write_text("".join(f"{t:.6f}\n" for t in times))
    intr = seq.parent / "calib" / "camera_intrinsics"
    intr.mkdir(parents=True)
    big = cal.resized(cal.width * 2, cal.height * 2)
    for stem in ("dalsa_gray0", "dalsa_rgb0"):
        (intr / f"{stem}.yaml").write_text(
            f"%YAML:1.0\n---\nmodel_type: PINHOLE\ncamera_name: camera\nimage_width: {big.width}\n"
            f"image_height: {big.height}\ndistortion_parameters:\n   k1: 0.0\n   k2: 0.0\n   p1: 0.0\n   p2: 0.0\n"
            f"projection_parameters:\n   fx: {big.fx}\n   fy: {big.fy}\n   cx: {big.cx}\n   cy: {big.cy}\n")
    tf = {"T_xsens_gray0": rigid(2), "T_xsens_vlp16": rigid(3), "T_rgb0_vlp16": rigid(4), "T_gray0_gray1": rigid(5),
          "T_rgb0_rgb1": rigid(6)}
    ext = seq.parent / "calib" / "extrinsics"
    ext.mkdir()
    # the published chain repeats the key T_xsens_rgb0 (its second entry is RGB1): kept here
    (ext / "calib_chain.yaml").write_text("".join(_cv_matrix(k, v) for k, v in tf.items())
                                          + _cv_matrix("T_xsens_rgb0", rigid(7)) + _cv_matrix("T_xsens_rgb0", rigid(8)))
    vlp16_from_gray0 = np.linalg.inv(tf["T_xsens_vlp16"]) @ tf["T_xsens_gray0"]
    world_vlp16 = Trajectory.from_matrices(gt.timestamps_s, gt.matrices() @ np.linalg.inv(vlp16_from_gray0))
    (seq / f"{seq.name}_GT_output.txt").write_text("".join(
        f"{t:.6f} " + " ".join(f"{v:.9f}" for v in (*p, *q)) + "\n"
        for t, p, q in zip(world_vlp16.timestamps_s, world_vlp16.positions, world_vlp16.quat_xyzw, strict=True)))
    return seq, tf


def write_finnforest(seq: Path, frames: list[np.ndarray], times: np.ndarray, gt: Trajectory,
                     cal: Calibration) -> Path:
    """A FinnForest rectified sequence: images_cam2_sr22555667/ and images_cam3_sr22555660/ PNGs, the two time
    files, GT_<seq>.txt (tab-separated 3x4 by index), stereoParam_cam23.YAML (OpenCV, rectified P1/P2)."""
    tag = seq.name.split("_")[0]
    for cam in ("images_cam2_sr22555667", "images_cam3_sr22555660"):
        (seq / cam).mkdir(parents=True)
        for i, img in enumerate(frames):
            cv2.imwrite(str(seq / cam / f"{i:06d}.png"), _grey(img))
    ns = np.round(times * 1e9).astype(np.int64)
    (seq / f"timestampSecNanoSec_{tag}.txt").write_text("".join(f"{n // 10**9} {n % 10**9}\n" for n in ns))
    (seq / f"times_{tag}.txt").write_text("".join(f"{t:.6f}\n" for t in times))
    m = gt.matrices()[:, :3, :].reshape(-1, 12)
    (seq / f"GT_{tag}.txt").write_text("".join("\t".join(f"{v:.9f}" for v in row) + "\n" for row in m))
    p = np.array([[cal.fx, 0.0, cal.cx, 0.0], [0.0, cal.fy, cal.cy, 0.0], [0.0, 0.0, 1.0, 0.0]])
    (seq / "stereoParam_cam23.YAML").write_text("%YAML:1.0\n---\n" + _cv_matrix("P1", p) + _cv_matrix("P2", p))
    (seq / "ReadMe.txt").write_text("rectified images\n")
    return seq
