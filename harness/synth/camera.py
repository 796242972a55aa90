"""The synthetic camera: pinhole intrinsics from the field of view, optional radtan distortion, pixel rays.

Camera frame: x right, y down, z forward (OpenCV). Rays are rendered on an undistorted ("ideal") pinhole grid that
is enlarged when distortion is on, then warped to the distorted sensor with one ``cv2.remap``, so the image stays
exactly consistent with the calibration written beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from harness.calibration import Calibration, DistortionModel
from harness.synth.presets import CameraParams


@dataclass(frozen=True)
class SynthCamera:
    """Intrinsics of the output images and the ideal grid the renderer casts rays through."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    dist_coeffs: tuple[float, ...]  # k1 k2 p1 p2, empty without distortion
    render_width: int
    render_height: int
    render_cx: float
    render_cy: float

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def calibration(self, fps: float, name: str) -> Calibration:
        if self.dist_coeffs:
            return Calibration(name=name, width=self.width, height=self.height, fx=self.fx, fy=self.fy, cx=self.cx,
                               cy=self.cy, distortion=DistortionModel.radtan, distortion_coeffs=list(self.dist_coeffs),
                               fps=fps)
        return Calibration(name=name, width=self.width, height=self.height, fx=self.fx, fy=self.fy, cx=self.cx,
                           cy=self.cy, fps=fps)

    def ray_grid(self) -> np.ndarray:
        """(Hr, Wr, 3) float32 camera-frame ray per ideal pixel, scaled so the z component is 1 (t = depth)."""
        u = (np.arange(self.render_width, dtype=np.float32) - np.float32(self.render_cx)) / np.float32(self.fx)
        v = (np.arange(self.render_height, dtype=np.float32) - np.float32(self.render_cy)) / np.float32(self.fy)
        rays = np.empty((self.render_height, self.render_width, 3), np.float32)
        rays[..., 0] = u[None, :]
        rays[..., 1] = v[:, None]
        rays[..., 2] = 1.0
        return rays

    def distortion_maps(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Maps for ``cv2.remap(ideal, mx, my)`` producing the distorted sensor image, or None without distortion."""
        if not self.dist_coeffs:
            return None
        return _undistorted_positions(self)


def make_camera(params: CameraParams) -> SynthCamera:
    """Intrinsics: square pixels, principal point at the image centre (pixel-centre convention)."""
    w, h = params.width, params.height
    fx = (w / 2.0) / np.tan(np.radians(params.hfov_deg) / 2.0)
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    if not params.distortion:
        return SynthCamera(w, h, fx, fx, cx, cy, (), w, h, cx, cy)
    coeffs = tuple(float(c) for c in params.radtan)
    base = SynthCamera(w, h, fx, fx, cx, cy, coeffs, w, h, cx, cy)
    mx, my = _undistorted_positions(base)
    x0, x1 = float(np.floor(mx.min())) - 2, float(np.ceil(mx.max())) + 2
    y0, y1 = float(np.floor(my.min())) - 2, float(np.ceil(my.max())) + 2
    rw, rh = int(x1 - x0) + 1, int(y1 - y0) + 1
    return SynthCamera(w, h, fx, fx, cx, cy, coeffs, rw, rh, cx - x0, cy - y0)


def _undistorted_positions(cam: SynthCamera) -> tuple[np.ndarray, np.ndarray]:
    """For every distorted sensor pixel, where it lies on the ideal render grid (float32 maps)."""
    xs, ys = np.meshgrid(np.arange(cam.width, dtype=np.float64), np.arange(cam.height, dtype=np.float64))
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
    if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4.x spelling of the iterative variant
        und = cv2.undistortPointsIter(pts, cam.K, np.asarray(cam.dist_coeffs), None, None, criteria)
    else:
        und = cv2.undistortPoints(pts, cam.K, np.asarray(cam.dist_coeffs), None, None, None, criteria)
    und = und.reshape(-1, 2)
    mx = (und[:, 0] * cam.fx + cam.render_cx).reshape(cam.height, cam.width).astype(np.float32)
    my = (und[:, 1] * cam.fy + cam.render_cy).reshape(cam.height, cam.width).astype(np.float32)
    return mx, my
