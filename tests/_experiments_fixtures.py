"""Fixtures of the experiments tests: a short synthetic forest clip and experiment files running orbslam3 on it."""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path

import yaml

#: Frames and size of the test clip: short enough for a few seconds per orbslam3 run on 2 shared cores.
CLIP_FRAMES = 70
CLIP_SIZE = (320, 240)
CLIP_PRESET = "synthetic_forest"


def clip_dataset() -> str:
    """The catalog dataset the tests run on (generated once per session under HARNESS_CACHE by harness.synth)."""
    from harness.settings import data_root
    from harness.synth import ensure_dataset

    ensure_dataset(CLIP_PRESET, data_root(), progress=False)
    return CLIP_PRESET


def write_experiment(path: Path, name: str, dataset: str, *, grid: dict | None = None, params: dict | None = None,
                     repeats: int = 2, frames: int = CLIP_FRAMES, **extra: object) -> Path:
    data = {
        "name": name,
        "systems": ["orbslam3"],
        "datasets": [dataset],
        "repeats": repeats,
        "input": {"head": frames, "resize": list(CLIP_SIZE)},
        "timeout_s": 120,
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
