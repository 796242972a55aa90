"""A short clean synthetic sequence for the run tests (rendered once per test cache)."""

from __future__ import annotations

from pathlib import Path

from harness.datasets.canonical import is_canonical

# the trail preset without sensor noise, blur, light change or wind, 3.3 m at 15 Hz: ORB-SLAM3 tracks it (the
# catalog's synthetic_trail, with its noise and dappled light, loses ORB-SLAM3 after a few frames)
CLEAN = {"frames": 100, "lighting": 0.0, "wind": 0.0, "noise": 0.0, "blur": 0.0, "motion": {"length_m": 3.3}}


def clean_sequence(cache: Path) -> Path:
    out = Path(cache) / "test-run-sequences" / "clean_trail_100"
    if not is_canonical(out):
        from harness.synth.generate import generate
        from harness.synth.presets import make_params

        generate(make_params("trail", **CLEAN), out, workers=1, overwrite=True, name=out.name)
    return out
