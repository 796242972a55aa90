"""Settings of the appearance pipeline and the fixed conventions of the statistics (Garforth & Webb, III-D)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pydantic import BaseModel, ConfigDict, Field

from harness.appearance.crop import Crop
from harness.errors import DatasetError, validated

if TYPE_CHECKING:
    from harness.datasets.sequence import Sequence

#: Bumped whenever a definition below changes, so cached tables computed under the old one are not reused.
CONVENTIONS_VERSION = 1

SIFT_FEATURES = 100
LOWE_RATIO = 0.75
RANSAC_THRESHOLD_PX = 3.0
MIN_HOMOGRAPHY_MATCHES = 4
LAPLACIAN_SIZE = (320, 240)  # width, height
HISTOGRAM_BINS = 256


class AppearanceSettings(BaseModel):
    """What the user may choose; everything else is a fixed convention (:data:`CONVENTIONS`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    fps: float | None = Field(
        default=10.0,
        gt=0,
        description="Resample to this rate (Hz) by timestamp before the statistics; None keeps every frame.",
    )
    skip: int = Field(
        default=30, ge=0, description="Source frames dropped at the start (camera auto-calibration artefacts)."
    )
    crop: Crop = Field(default=Crop.none, description="Crop applied to the grey frames: none, top-half or bottom-half.")

    @classmethod
    def from_options(cls, **values: Any) -> AppearanceSettings:
        """Validate, turning a pydantic error into a :class:`ConfigError` naming the field."""
        return validated(cls, values, expected="fps > 0 or none, skip >= 0, crop none|top-half|bottom-half")


def kept_frames(seq: Sequence, settings: AppearanceSettings) -> Sequence:
    """The frames the statistics see: skip the first ``skip`` frames, resample to ``fps``, 8-bit grey, crop."""
    kept = seq.skip(settings.skip)
    if settings.fps is not None:
        kept = kept.resample(settings.fps)
    kept = kept.grey().crop(settings.crop.value)
    if len(kept) == 0:
        raise DatasetError(
            f"no frames left after skipping {settings.skip} of {len(seq)} frames",
            file=seq.source.path,
            field="skip",
            expected=f"fewer than {len(seq)} skipped frames",
            hint="lower --skip",
        )
    return kept


#: The fixed definitions, written into every summary.json.
CONVENTIONS: dict[str, Any] = {
    "version": CONVENTIONS_VERSION,
    "reference": "Garforth & Webb, 'Visual Appearance Analysis of Forest Scenes for Monocular SLAM', Methods III-D",
    "order": "skip the first `skip` source frames, then resample to `fps`, then 8-bit grey, then crop",
    "resample": "nearest source frame to each point of a 1/fps grid starting at the first kept frame; "
    "every frame kept when the source's median frame interval is >= 1/fps",
    "grey": "OpenCV COLOR_BGR2GRAY on 8-bit images",
    "normalisation": "intensity / 255 as float64",
    "luminance": "mean normalised intensity",
    "contrast": "RMS contrast: population standard deviation / mean of normalised intensity; empty when the mean is 0",
    "change": "absolute difference to the previous kept frame; empty on the first kept frame",
    "kl_divergence": "D(I_t || I_t-1) = sum p_t log(p_t / p_t-1), natural log, 256-bin histograms of the 8-bit grey "
    "images smoothed as p = (h + 1) / (N + 256)",
    "laplacian_var": "population variance of cv2.Laplacian(img_8bit, CV_64F, ksize=1) after cv2.resize to 320x240 "
    "with INTER_AREA",
    "sift_matches": "cv2.SIFT_create(nfeatures=100) on the 8-bit grey frame at source resolution after crop; "
    "BFMatcher NORM_L2 knnMatch k=2 from frame t-1 (query) to frame t (train); good when d1 < 0.75 d2; "
    "a query with fewer than 2 neighbours is not good",
    "reprojected_mse": "cv2.findHomography(good matches t-1 -> t, RANSAC, 3 px); frame t-1 (normalised, float64) "
    "warped into frame t with INTER_LINEAR; mean squared difference over the pixels of frame t whose centre maps "
    "into [0, w-1] x [0, h-1] of frame t-1; empty when fewer than 4 good matches or no homography",
    "index": "0-based index of the frame in the source sequence (before skip and resampling)",
    "timestamp": "seconds, as the source gives them",
    "summary_quantiles": "numpy.percentile with linear interpolation over the non-empty values",
}
