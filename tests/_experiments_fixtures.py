"""Fixtures of the experiments tests: a short synthetic forest clip and experiment files running orbslam3 on it."""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path

import yaml

#: Frames and size of the test clip: short enough for a few seconds per orbslam3 run on 2 shared cores. Measured:
#: orbslam3 at 1000 features tracks ~96 % of these frames (status ok); at 150 features it never initialises.
CLIP_FRAMES = 70
CLIP_RENDERED = 80
CLIP_SIZE = (320, 240)
CLIP_NAME = "trail_clip80"


def clip_dataset() -> str:
    """A canonical dir with the first 80 frames (640x480) of the catalog's synthetic_trail and their ground truth,
    rendered once per session under the data root with harness.synth (runs resize them to 320x240)."""
    import json
    import shutil
    import tempfile

    from harness.datasets.canonical import CanonicalWriter
    from harness.formats.tum import write_tum
    from harness.settings import data_root
    from harness.synth import catalog_params, ground_truth, make_renderer
    from harness.synth.camera import make_camera
    from harness.synth.generate import frame_times_s

    out = data_root() / CLIP_NAME
    if (out / "groundtruth.tum").is_file():
        return str(out)
    params = catalog_params("synthetic_trail")
    calibration = make_camera(params.camera).calibration(params.fps, CLIP_NAME)
    times = frame_times_s(params)[:CLIP_RENDERED]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{CLIP_NAME}.", dir=out.parent))
    renderer = make_renderer(params)
    with CanonicalWriter(tmp, calibration) as writer:
        for i, t in enumerate(times):
            writer.write(float(t), renderer.render(i).image)
        writer.write_manifest({"name": CLIP_NAME, "source": "synthetic", "frames": CLIP_RENDERED,
                               "params": json.loads(params.model_dump_json())})
    write_tum(tmp / "groundtruth.tum", ground_truth(params).subset(slice(0, CLIP_RENDERED)))
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    return str(out)


def write_experiment(path: Path, name: str, dataset: str, *, grid: dict | None = None, params: dict | None = None,
                     repeats: int = 2, frames: int = CLIP_FRAMES, **extra: object) -> Path:
    data = {
        "name": name,
        "systems": ["orbslam3"],
        "datasets": [dataset],
        "repeats": repeats,
        "input": {"head": frames, "resize": list(CLIP_SIZE)},
        "timeout_s": 600,
        "memory_limit_mb": 2048,
        "appearance": True,
        **({"grid": grid} if grid else {}),
        **({"params": params} if params else {}),
        **extra,
    }
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def stored_rows(db: Path) -> list[tuple[str, str, str]]:
    """(run_id, key, status) of every row in a runs.sqlite, read with plain sqlite3."""
    with sqlite3.connect(db) as conn:
        return conn.execute("SELECT run_id, key, status FROM runs ORDER BY created_at").fetchall()


def harness_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


#: The blackout clip: the test clip with these fed frames covered by a flat grey image (the lens covered), so that
#: a tracking system loses track there and has to start again after it.
BLACKOUT_FRAMES = range(30, 42)
BLACKOUT_NAME = "trail_blackout80"


def blackout_dataset() -> str:
    """:func:`clip_dataset` with the frames :data:`BLACKOUT_FRAMES` flat grey (value 128), made once per session
    beside it; the ground truth and times are the clip's."""
    import shutil
    import tempfile

    import cv2
    import numpy as np

    from harness.settings import data_root

    out = data_root() / BLACKOUT_NAME
    if (out / "groundtruth.tum").is_file():
        return str(out)
    clip = Path(clip_dataset())
    tmp = Path(tempfile.mkdtemp(prefix=f".{BLACKOUT_NAME}.", dir=out.parent)) / BLACKOUT_NAME
    shutil.copytree(clip, tmp)
    for i in BLACKOUT_FRAMES:
        path = tmp / "images" / f"{i:06d}.png"
        image = cv2.imread(str(path))
        cv2.imwrite(str(path), np.full_like(image, 128))
    manifest = tmp / "manifest.json"
    manifest.write_text(manifest.read_text().replace(f'"name": "{CLIP_NAME}"', f'"name": "{BLACKOUT_NAME}"'))
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    shutil.rmtree(tmp.parent, ignore_errors=True)
    return str(out)
