"""Undistorting a sequence to a pinhole camera with the same intrinsics (for systems without its distortion
model, e.g. a fisheye T265 for ORB-SLAM2, SVO or LSD-SLAM).

Equidistant (Kannala-Brandt) images are remapped with OpenCV's fisheye model, radial-tangential ones with its
plumb-bob model; the new camera keeps fx, fy, cx, cy and the image size, so a wide fisheye loses its periphery
rather than squeezing it. The remap tables are computed once, on the first frame.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

from harness.calibration import Calibration, DistortionModel
from harness.datasets.sequence import Sequence
from harness.errors import CalibrationError


def pinhole_of(cal: Calibration) -> Calibration:
    """The undistorted camera: same intrinsics and size, no distortion, named as rectified."""
    return cal.model_copy(update={"distortion": DistortionModel.none, "distortion_coeffs": [],
                                  "name": f"{cal.name} (rectified from {cal.distortion.value})"})


def _remapper(cal: Calibration) -> Callable[[np.ndarray], np.ndarray]:
    K, D, size = cal.K, cal.opencv_dist(), (cal.width, cal.height)
    if cal.distortion == DistortionModel.equidistant:
        maps = cv2.fisheye.initUndistortRectifyMap(K, D.reshape(4, 1), np.eye(3), K, size, cv2.CV_16SC2)
    elif cal.distortion == DistortionModel.radtan:
        maps = cv2.initUndistortRectifyMap(K, D, None, K, size, cv2.CV_16SC2)
    else:
        raise CalibrationError(f"cannot rectify the '{cal.distortion.value}' model", field="distortion",
                               expected="equidistant or radtan")
    return lambda img: cv2.remap(img, maps[0], maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)


def rectified(seq: Sequence) -> Sequence:
    """``seq`` undistorted to :func:`pinhole_of` its calibration (unchanged when it has no distortion)."""
    cal = seq.calibration
    if cal.distortion == DistortionModel.none:
        return seq
    remap = _remapper(cal)
    return seq._transform(remap, pinhole_of(cal))
