"""What ORB-SLAM2 and ORB-SLAM3 share: their ORB parameters, vocabulary handling and the ORB block of their
settings files."""

from __future__ import annotations

from pathlib import Path

from pydantic import ConfigDict, Field

from harness.calibration import Calibration
from harness.errors import ConfigError, closest, validated
from harness.formats.opencv_yaml import Entry
from harness.progress import ProgressFn
from harness.run.resolved import ResolvedInput
from runners._pacing import PacingParams


class OrbParams(PacingParams):
    """The ORB extractor parameters, vocabulary and pacing of ORB-SLAM2 and ORB-SLAM3 (defaults: their monocular
    examples; pacing: lockstep)."""

    model_config = ConfigDict(extra="forbid")

    n_features: int = Field(1000, ge=100, le=20000, description="ORBextractor.nFeatures: ORB features per image.")
    scale_factor: float = Field(1.2, gt=1.0, le=2.0, description="ORBextractor.scaleFactor between pyramid levels.")
    n_levels: int = Field(8, ge=1, le=16, description="ORBextractor.nLevels: pyramid levels.")
    ini_th_fast: int = Field(20, ge=1, le=255, description="ORBextractor.iniThFAST: initial FAST threshold.")
    min_th_fast: int = Field(7, ge=1, le=255, description="ORBextractor.minThFAST: FAST threshold fallback.")
    vocab: Path | None = Field(
        None, description="DBoW2 text vocabulary (e.g. the official ORBvoc.txt); None uses the harness default."
    )

    def orb_settings(self) -> dict[str, float | int]:
        """The ``ORBextractor.*`` keys of the systems' settings files."""
        return {key: getattr(self, name) for key, name in SETTINGS_KEYS.items()}


#: Settings-file key -> OrbParams field.
SETTINGS_KEYS = {
    "nFeatures": "n_features",
    "scaleFactor": "scale_factor",
    "nLevels": "n_levels",
    "iniThFAST": "ini_th_fast",
    "minThFAST": "min_th_fast",
}


def orb_from_settings_keys(orb: dict | OrbParams | None) -> tuple[OrbParams, bool]:
    """``(params, rgb)`` from OrbParams or a dict in the settings file's own keys (``nFeatures`` ..., plus ``rgb``:
    Camera.RGB); an unknown key raises ConfigError naming it."""
    if isinstance(orb, OrbParams):
        return orb, False
    values = dict(orb or {})
    rgb = bool(values.pop("rgb", False))
    for key in values:
        if key not in SETTINGS_KEYS:
            valid = [*SETTINGS_KEYS, "rgb"]
            raise ConfigError(f"ORB parameters: unknown key '{key}'", field=key, expected=", ".join(valid),
                              hint=closest(key, valid) or None)  # fmt: skip
    params = validated(OrbParams, {SETTINGS_KEYS[k]: v for k, v in values.items()}, prefix="ORB parameters: ")
    return params, rgb


#: The inputs the ORB systems declare: their parameter ``vocab``, a DBoW2 vocabulary file.
ORB_INPUTS = ("vocab",)


class OrbVocabularyMixin:
    """For runners whose parameters are :class:`OrbParams`: which DBoW2 vocabulary a run uses (the parameter
    ``vocab``, else the harness-built default), recorded as the run's resolved input ``vocabulary`` (path, sha256,
    k, levels) in its config.yaml and store row."""

    def vocabulary(self, params: OrbParams) -> Path:
        """params.vocab (e.g. the official ORBvoc.txt), else the harness default (built once on first use)."""
        from harness.vocab import resolve_vocabulary

        return resolve_vocabulary(params.vocab)

    def resolved_inputs(self, params: OrbParams, progress: ProgressFn | None = None) -> dict[str, ResolvedInput]:
        """``vocabulary``: the file :meth:`vocabulary` resolves, its sha256, branching factor ``k`` and depth
        ``levels`` (the default is built now, reporting to ``progress``, when it does not exist yet)."""
        from harness.vocab import default_vocabulary, vocabulary_info

        if params.vocab is None and progress is not None:
            default_vocabulary(progress=progress)  # built once, with its progress, before the system starts
        info = vocabulary_info(self.vocabulary(params))
        return {"vocabulary": ResolvedInput.of_file(Path(str(info["path"])), str(info["sha256"]), k=info["k"],
                                                    levels=info["levels"])}


_VIEWER = (
    ("KeyFrameSize", 0.05),
    ("KeyFrameLineWidth", 1.0),
    ("GraphLineWidth", 0.9),
    ("PointSize", 2.0),
    ("CameraSize", 0.08),
    ("CameraLineWidth", 3.0),
    ("ViewpointX", 0.0),
    ("ViewpointY", -0.7),
    ("ViewpointZ", -1.8),
    ("ViewpointF", 500.0),
)


def orb_entries(p: OrbParams) -> list[Entry]:
    """The ``ORBextractor.*`` and ``Viewer.*`` entries of an ORB-SLAM settings file."""
    orb: list[Entry] = [(f"ORBextractor.{k}", v) for k, v in p.orb_settings().items()]
    return [*orb, None, *((f"Viewer.{k}", v) for k, v in _VIEWER)]


def settings_comment(cal: Calibration) -> str:
    """The comment line of an ORB-SLAM settings file: the calibration's name (escaped by the writer: it may come
    from a folder's name) and size."""
    return f"{cal.name or 'camera'}: {cal.width}x{cal.height} (generated by harness)"
