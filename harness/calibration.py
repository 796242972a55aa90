"""The camera calibration schema shared by every dataset and system.

Intrinsics are in pixels for the stored ``width`` x ``height``. ``T_body_cam`` maps camera coordinates into the
body (IMU / robot) frame, row-major 4x4. The schema does no I/O: calibration files are read and written in
:mod:`harness.formats` (:mod:`harness.formats.calibration` for every format), each wrapped system's own settings file
beside its runner in ``runners/``.
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from harness.errors import CalibrationError, validated


class DistortionModel(str, Enum):
    none = "none"
    radtan = "radtan"  # k1 k2 p1 p2 [k3], OpenCV plumb-bob
    equidistant = "equidistant"  # k1 k2 k3 k4, Kannala-Brandt / OpenCV fisheye
    fov = "fov"  # omega, Devernay-Faugeras (ATAN)


_N_COEFFS: dict[DistortionModel, tuple[int, ...]] = {
    DistortionModel.none: (0,),
    DistortionModel.radtan: (4, 5),
    DistortionModel.equidistant: (4,),
    DistortionModel.fov: (1,),
}


class CalibrationSource(str, Enum):
    """Where a run's calibration came from (``calibration`` in metrics.json, the results store and runs.csv)."""

    supplied = "supplied"  # given for the run: `harness run --calibration FILE`, input.calibration
    dataset = "dataset"  # the dataset's own files, or the public values the catalog ships for it
    template = "template"  # a catalog template (user_supplied: true) whose intrinsics the user should replace
    placeholder = "placeholder"  # the harness's guess for a dataset without one: fx = fy = width, centred


#: The name every placeholder calibration starts with (an older harness marked one only by this name and
#: ``user_supplied: true``).
PLACEHOLDER_NAME = "placeholder for "


class PrincipalPointError(ValueError):
    """The principal point lies outside the image (raised inside pydantic validation; ``field`` names the axis)."""

    def __init__(self, axis: str, value: float, size: int) -> None:
        self.field = axis
        dim = "width" if axis == "cx" else "height"
        super().__init__(
            f"principal point {axis} = {value:g} lies outside the image ({dim} {size} pixels): expected "
            f"-0.5 <= {axis} <= {size - 0.5:g} (pixel centres, the top-left pixel at 0); intrinsics for another "
            f"image size or in normalised units?"
        )


#: The largest |R R^T - I| accepted in a rigid transform read from a file (6 significant digits give about 1e-6).
RIGID_TOL = 1e-4


class Calibration(BaseModel):
    """A pinhole camera with optional distortion, for images of ``width`` x ``height`` pixels."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)  # every number finite

    name: str = Field("", description="Free-text name, e.g. 'EuRoC cam0'.")
    width: int = Field(gt=0, description="Image width in pixels.")
    height: int = Field(gt=0, description="Image height in pixels.")
    fx: float = Field(gt=0, description="Focal length x, pixels.")
    fy: float = Field(gt=0, description="Focal length y, pixels.")
    cx: float = Field(description="Principal point x, pixels.")
    cy: float = Field(description="Principal point y, pixels.")
    distortion: DistortionModel = DistortionModel.none
    distortion_coeffs: list[float] = Field(default_factory=list, description="Coefficients of the distortion model.")
    fps: float | None = Field(None, gt=0, description="Nominal frame rate, Hz.")
    T_body_cam: list[list[float]] | None = Field(None, description="4x4 body-from-camera transform, row-major.")
    user_supplied: bool = Field(
        False, description="True for templates whose intrinsics the user must fill in from their own calibration."
    )
    placeholder: bool = Field(
        False, description="True for the harness's guess (fx = fy = width, centred) when a dataset has none: not a "
        "calibration at all."
    )

    @model_validator(mode="before")
    @classmethod
    def _older_placeholder(cls, data: object) -> object:
        """A placeholder written by an older harness (``user_supplied: true``, its name, no ``placeholder`` key)
        reads as a placeholder, not as a template."""
        if (isinstance(data, dict) and "placeholder" not in data and data.get("user_supplied") is True
                and str(data.get("name", "")).startswith(PLACEHOLDER_NAME)):
            return {**data, "user_supplied": False, "placeholder": True}
        return data

    @field_validator("T_body_cam")
    @classmethod
    def _check_transform(cls, value: list[list[float]] | None) -> list[list[float]] | None:
        if value is None:
            return None
        arr = np.asarray(value, dtype=float)
        if arr.shape != (4, 4):
            raise ValueError(f"T_body_cam must be 4x4, got shape {arr.shape}")
        if not np.allclose(arr[3], [0, 0, 0, 1]):
            raise ValueError("T_body_cam last row must be [0, 0, 0, 1]")
        rot = arr[:3, :3]
        err = float(np.abs(rot @ rot.T - np.eye(3)).max())
        if err > RIGID_TOL or np.linalg.det(rot) < 0:
            what = "a reflection (det < 0)" if err <= RIGID_TOL else f"not orthonormal (max |R R^T - I| = {err:.3g})"
            raise ValueError(f"T_body_cam is not a rigid transform: its rotation is {what}; expected an orthonormal "
                             f"rotation, max |R R^T - I| <= {RIGID_TOL:g} (it is not normalised silently)")
        return value

    @model_validator(mode="after")
    def _check_coeffs(self) -> Calibration:
        allowed = _N_COEFFS[self.distortion]
        if len(self.distortion_coeffs) not in allowed:
            raise ValueError(
                f"distortion '{self.distortion.value}' takes {' or '.join(map(str, allowed))} coefficients, "
                f"got {len(self.distortion_coeffs)}"
            )
        return self

    @model_validator(mode="after")
    def _check_principal_point(self) -> Calibration:
        for axis, value, size in (("cx", self.cx, self.width), ("cy", self.cy, self.height)):
            if not -0.5 <= value <= size - 0.5:
                raise PrincipalPointError(axis, value, size)
        return self

    def source(self, supplied: bool) -> CalibrationSource:
        """Where this calibration came from; ``supplied``: it was given for the run."""
        if supplied:
            return CalibrationSource.supplied
        if self.placeholder:
            return CalibrationSource.placeholder
        return CalibrationSource.template if self.user_supplied else CalibrationSource.dataset

    def to_dict(self) -> dict:
        """The fields as JSON values, ``placeholder`` only when set (so that a real calibration dumps, and hashes,
        as it did before the field existed)."""
        data = self.model_dump(mode="json")
        if not self.placeholder:
            data.pop("placeholder")
        return data

    @property
    def K(self) -> np.ndarray:
        """3x3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def T_body_cam_matrix(self) -> np.ndarray | None:
        return None if self.T_body_cam is None else np.asarray(self.T_body_cam, dtype=float)

    def opencv_dist(self) -> np.ndarray:
        """Distortion coefficients as OpenCV expects them for this model (empty for none)."""
        return np.asarray(self.distortion_coeffs, dtype=float)

    def resized(self, width: int, height: int) -> Calibration:
        """The calibration for the image resized to ``width`` x ``height`` (pixel-centre convention)."""
        sx, sy = width / self.width, height / self.height
        return self.model_copy(
            update={
                "width": width,
                "height": height,
                "fx": self.fx * sx,
                "fy": self.fy * sy,
                "cx": (self.cx + 0.5) * sx - 0.5,
                "cy": (self.cy + 0.5) * sy - 0.5,
            }
        )

    def cropped(self, x0: int, y0: int, width: int, height: int) -> Calibration:
        """The calibration for the crop whose top-left pixel is (x0, y0)."""
        if x0 < 0 or y0 < 0 or x0 + width > self.width or y0 + height > self.height:
            raise CalibrationError(
                f"crop {width}x{height}+{x0}+{y0} lies outside the {self.width}x{self.height} image"
            )
        return self.model_copy(update={"width": width, "height": height, "cx": self.cx - x0, "cy": self.cy - y0})

    def check_image_size(self, width: int, height: int, source: str | Path) -> None:
        """Raise :class:`CalibrationError` naming both sizes if an image does not match this calibration."""
        if (width, height) != (self.width, self.height):
            raise CalibrationError(
                f"image is {width}x{height} but the calibration is for {self.width}x{self.height}",
                file=source,
                field="width/height",
                expected=f"{self.width}x{self.height}",
            )

    @classmethod
    def from_dict(cls, data: dict, source: str | Path | None = None) -> Calibration:
        return validated(cls, data, CalibrationError, file=source)
