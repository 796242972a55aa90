"""Helpers the systems' settings exporters share (each exporter lives beside its runner).

Our calibration schema (:class:`harness.calibration.Calibration`) uses the OpenCV pixel convention: the centre of
the top-left pixel is (0, 0). Formats with relative intrinsics (DSO/TUM-mono camera.txt, LSD-SLAM FOV, SVO ATAN)
use ``fx = fx_rel * width``, ``cx = cx_rel * width - 0.5``; COLMAP puts the centre of the top-left pixel at
(0.5, 0.5), so its principal point is ours + 0.5. Every exporter returns the file text, built by the one writer
of its format in :mod:`harness.formats` (which escapes user text in comments and raises
:class:`~harness.errors.SettingsError` for what the file cannot hold), and raises :class:`CalibrationError` when
the target system cannot represent the distortion model.
"""

from __future__ import annotations

from harness.calibration import Calibration, DistortionModel
from harness.errors import CalibrationError

#: what to do with a fisheye camera (ROVER's T265) for a system without a fisheye model
FISHEYE_HINT = ("a fisheye (equidistant) camera: rectify it (input.rectify=true), run a system with a fisheye model "
                "on it (orbslam3, dso, colmap), or choose a pinhole camera of the dataset (input.camera=..., see "
                "`harness dataset info`)")


def require_fps(cal: Calibration, system: str) -> float:
    """The calibration's frame rate (Hz); a CalibrationError naming ``system`` when it has none."""
    if cal.fps is None:
        raise CalibrationError(
            f"{system} settings need the frame rate", field="fps", expected="fps: N in the calibration"
        )
    return cal.fps


def radtan_or_none(cal: Calibration, system: str) -> list[float]:
    """The radial-tangential coefficients (zeros without distortion); any other model is refused for ``system``."""
    if cal.distortion == DistortionModel.none:
        return [0.0, 0.0, 0.0, 0.0]
    if cal.distortion == DistortionModel.radtan:
        return list(cal.distortion_coeffs)
    raise CalibrationError(
        f"{system} supports pinhole with radial-tangential distortion only, not '{cal.distortion.value}'",
        field="distortion",
        expected="none or radtan; undistort the images first",
        hint=FISHEYE_HINT if cal.distortion == DistortionModel.equidistant else None,
    )


def refuse_k3(cal: Calibration, what: str) -> None:
    """Refuse a non-zero k3 for a model that has only ``k1 k2 p1 p2`` (``what`` names the target model)."""
    if len(cal.distortion_coeffs) == 5 and cal.distortion_coeffs[4] != 0:
        raise CalibrationError(f"{what} has no k3", field="distortion_coeffs", expected="k1 k2 p1 p2 (k3 = 0)")


def relative_intrinsics(cal: Calibration) -> tuple[float, float, float, float]:
    """(fx/w, fy/h, (cx+0.5)/w, (cy+0.5)/h): the PTAM/ATAN relative convention of LSD-SLAM, DSO and SVO."""
    return cal.fx / cal.width, cal.fy / cal.height, (cal.cx + 0.5) / cal.width, (cal.cy + 0.5) / cal.height


def crop_line(cal: Calibration, out_size: tuple[int, int]) -> str:
    """Line 3 of the DSO/LSD-SLAM camera files: ``none`` when nothing is undistorted or resized, else ``crop``."""
    unchanged = cal.distortion == DistortionModel.none and tuple(out_size) == (cal.width, cal.height)
    return "none" if unchanged else "crop"
