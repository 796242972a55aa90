"""What a run folder records that the harness computes: the system's frames placed onto the fed ones, and the
harness's and host's provenance (written by :mod:`harness.run.folder`)."""

from __future__ import annotations

import os
import platform
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from harness import __version__
from harness.run.contract import FrameRecord
from harness.types.frames import FrameTable

#: The run's per-frame arrays over the N frames fed (the run's input order): a FrameTable whose ``state`` is
#: ``not_processed`` for frames the system never reported and ``segment`` -1 where unknown.
FrameArrays = FrameTable


def frame_arrays(
    source_index: np.ndarray, timestamps_s: np.ndarray, records: list[FrameRecord], tolerance_s: float = 1e-5
) -> tuple[FrameArrays, str | None]:
    """Place the system's records onto the fed frames by timestamp. Returns the arrays and a problem (records at
    times that were not fed) or None. Frames without a record get state ``not_processed``."""
    from scipy.spatial.transform import Rotation

    n = len(timestamps_s)
    t = np.asarray(timestamps_s, dtype=np.float64)
    arr = FrameArrays(
        index=np.asarray(source_index, dtype=np.int64),
        timestamps_s=t,
        state=np.array(["not_processed"] * n, dtype=object),
        segment=np.full(n, -1, dtype=np.int64),
        positions=np.full((n, 3), np.nan),
        quat_xyzw=np.full((n, 4), np.nan),
        n_tracked_points=np.zeros(n, dtype=np.int64),
        process_ms=np.full(n, np.nan),
    )
    if not records:
        return arr, None
    rt = np.array([r.timestamp_s for r in records])
    pos = np.clip(np.searchsorted(t, rt), 0, max(n - 1, 0))
    left = np.clip(pos - 1, 0, max(n - 1, 0))
    pos = np.where(np.abs(t[left] - rt) < np.abs(t[pos] - rt), left, pos)
    bad = np.abs(t[pos] - rt) > tolerance_s
    problem = None
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        problem = f"the system reported {int(bad.sum())} frames at times never fed (first: {rt[i]:.9f} s)"
    poses = [(k, r.pose_world_from_cam) for k, r in enumerate(records) if r.pose_world_from_cam is not None]
    for k, r in enumerate(records):
        if bad[k]:
            continue
        j = pos[k]
        arr.state[j] = r.state.value
        arr.segment[j] = r.segment
        arr.n_tracked_points[j] = r.n_tracked_points
        arr.process_ms[j] = r.process_ms
    if poses:
        ks = np.array([k for k, _ in poses])
        mats = np.stack([m for _, m in poses])
        keep = ~bad[ks]
        j = pos[ks[keep]]
        arr.positions[j] = mats[keep, :3, 3]
        arr.quat_xyzw[j] = Rotation.from_matrix(mats[keep, :3, :3]).as_quat()
    return arr, problem


_GIT: dict[str, Any] | None = None


def harness_info() -> dict[str, Any]:
    """Harness version and the git commit (and dirty flag) of the source tree, when it is a git checkout."""
    global _GIT
    if _GIT is None:
        repo = Path(__file__).resolve().parents[2]
        commit = dirty = None
        if (repo / ".git").exists():
            try:
                commit = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True,
                                        text=True, timeout=10).stdout.strip() or None  # fmt: skip
                status = subprocess.run(["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
                                        capture_output=True, text=True, timeout=10).stdout  # fmt: skip
                dirty = bool(status.strip()) if commit else None
            except (OSError, subprocess.TimeoutExpired):
                pass
        _GIT = {"version": __version__, "git_commit": commit, "git_dirty": dirty}
    return dict(_GIT)


def host_info() -> dict[str, Any]:
    try:
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 1024**3
    except (ValueError, OSError):
        mem = None
    return {
        "hostname": socket.gethostname(),
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "cpu_count": os.cpu_count(),
        "memory_gb": round(mem, 2) if mem else None,
    }
