"""Writers for the files of a run directory (layout and schema: :mod:`harness.run.schema`)."""

from __future__ import annotations

import json
import os
import platform
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from harness import __version__
from harness.formats.ply import write_ply
from harness.formats.settings_values import escape_text
from harness.formats.tum import write_tum
from harness.run.contract import ExecOutcome, FrameRecord, SystemOutput
from harness.run.schema import (
    CONFIG,
    FRAMES,
    KEYFRAMES,
    LOG,
    METRICS,
    POINTS,
    TRAJECTORY,
)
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


def write_outputs(run_dir: Path, frames: FrameArrays, output: SystemOutput | None) -> None:
    """trajectory.tum (every frame with a valid pose; empty when none), keyframes.tum and points.ply when present."""
    write_tum(run_dir / TRAJECTORY, frames.trajectory(), header=False)
    if output is not None and output.keyframes is not None:
        write_tum(run_dir / KEYFRAMES, output.keyframes, header=False)
    if output is not None and output.points is not None and len(output.points):
        write_ply(run_dir / POINTS, output.points, output.colours)


def write_log(run_dir: Path, header: list[str], outcome: ExecOutcome | None, footer: list[str]) -> Path:
    """``log.txt``: what the harness did, the system's stdout and stderr, and the status. The harness's own lines
    are escaped (:func:`~harness.formats.settings_values.escape_text`): a path or name holding a line break cannot
    add a line or a section marker that a reader of the log (the study's loop count) would take for the system's."""
    path = run_dir / LOG
    header, footer = [escape_text(line) for line in header], [escape_text(line) for line in footer]
    with open(path, "w", errors="replace") as fh:
        fh.write("\n".join(header) + "\n")
        if outcome is not None:
            for title, p in (("stdout", outcome.stdout_path), ("stderr", outcome.stderr_path)):
                fh.write(f"\n===== system {title} =====\n")
                try:
                    fh.write(Path(p).read_text(errors="replace"))
                except OSError as exc:
                    fh.write(f"(unreadable: {exc})\n")
        fh.write("\n===== harness =====\n" + "\n".join(footer) + "\n")
    return path


def write_json(path: Path, data: dict[str, Any]) -> Path:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False, default=_json_default) + "\n")
    tmp.replace(path)
    return path


def write_config(run_dir: Path, config: dict[str, Any]) -> Path:
    path = run_dir / CONFIG
    path.write_text(yaml.safe_dump(json.loads(json.dumps(config, default=_json_default)), sort_keys=False))
    return path


def metrics_path(run_dir: Path) -> Path:
    return run_dir / METRICS


def frames_path(run_dir: Path) -> Path:
    return run_dir / FRAMES


def _json_default(o: Any) -> Any:
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if hasattr(o, "value"):
        return o.value
    return str(o)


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
