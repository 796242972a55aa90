"""The run folder ``<out_root>/<system>/<dataset>/<run-id>/``: the one module that writes and reads its files.

A finished run, a crashed one (:mod:`harness.run.crashed`) and every reader (the store's rebuild, reports, the
study, the failure map) go through :class:`RunFolder`: ``config.yaml`` and ``metrics.json`` as the typed models of
:mod:`harness.run.schema`, ``frames.csv`` joined with ``trajectory.tum`` as a
:class:`~harness.types.frames.FrameTable` (:mod:`harness.formats.run_frames`), ``keyframes.tum``, ``points.ply``
and ``log.txt``. A run's frames are parsed once per process (:func:`frames_cache_info`): the table is shared,
read-only, and read again when either file changes (modification time, size or inode).
"""

from __future__ import annotations

import json
import re
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from harness.errors import HarnessError, os_error_line, validated
from harness.formats.ply import read_ply, write_ply
from harness.formats.run_frames import frame_columns, read_run_frames, write_run_frames
from harness.formats.settings_values import escape_text
from harness.formats.tum import read_tum, write_tum
from harness.run.contract import ExecOutcome, SystemOutput
from harness.run.schema import (
    CONFIG,
    FRAME_COLUMNS,
    FRAME_STATES,
    FRAMES,
    KEYFRAMES,
    LOG,
    METRICS,
    POINTS,
    RECORDING,
    REQUIRED_FILES,
    TRAJECTORY,
    WORK,
    RunConfig,
    RunDirError,
    RunMetrics,
)
from harness.types.frames import FrameTable
from harness.types.trajectory import Trajectory

#: The sections of log.txt that hold the system's own stdout and stderr (:meth:`RunFolder.write_log`).
_SYSTEM_LOG = re.compile(r"===== system (?:stdout|stderr) =====\n(.*?)(?=\n===== |\Z)", re.S)


@dataclass(frozen=True)
class RunFolder:
    """One run directory: where each of its files lives, its writers and its typed readers."""

    path: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(self.path))

    @property
    def config_path(self) -> Path:
        return self.path / CONFIG

    @property
    def metrics_path(self) -> Path:
        return self.path / METRICS

    @property
    def frames_path(self) -> Path:
        return self.path / FRAMES

    @property
    def trajectory_path(self) -> Path:
        return self.path / TRAJECTORY

    @property
    def keyframes_path(self) -> Path:
        return self.path / KEYFRAMES

    @property
    def points_path(self) -> Path:
        return self.path / POINTS

    @property
    def log_path(self) -> Path:
        return self.path / LOG

    @property
    def recording_path(self) -> Path:
        return self.path / RECORDING

    @property
    def work_path(self) -> Path:
        """The system's working directory (its input copy and native output)."""
        return self.path / WORK

    # writers

    def write_frames(self, frames: FrameTable, appearance: dict[str, np.ndarray] | None) -> Path:
        """``frames.csv`` (:func:`~harness.formats.run_frames.write_run_frames`)."""
        return write_run_frames(self.frames_path, frames, appearance)

    def write_outputs(self, frames: FrameTable, output: SystemOutput | None) -> None:
        """``trajectory.tum`` (every frame with a valid pose; empty when none), ``keyframes.tum`` and
        ``points.ply`` when the system reported them."""
        write_tum(self.trajectory_path, frames.trajectory(), header=False)
        if output is not None and output.keyframes is not None:
            write_tum(self.keyframes_path, output.keyframes, header=False)
        if output is not None and output.points is not None and len(output.points):
            write_ply(self.points_path, output.points, output.colours)

    def write_metrics(self, metrics: RunMetrics) -> Path:
        """``metrics.json``, written to a temporary name and renamed (a reader never sees half a file)."""
        return _write_json(self.metrics_path, metrics.model_dump(mode="json"))

    def write_config(self, config: RunConfig) -> Path:
        """``config.yaml``: the resolved configuration, in the field order of :class:`RunConfig`."""
        data = json.loads(json.dumps(config.model_dump(mode="python"), default=_json_default))
        self.config_path.write_text(yaml.safe_dump(data, sort_keys=False))
        return self.config_path

    def write_log(self, header: list[str], outcome: ExecOutcome | None, footer: list[str]) -> Path:
        """``log.txt``: what the harness did, the system's stdout and stderr, and the status. The harness's own
        lines are escaped (:func:`~harness.formats.settings_values.escape_text`): a path or name holding a line
        break cannot add a line or a section marker that a reader (:meth:`system_output`) would take for the
        system's."""
        header, footer = [escape_text(line) for line in header], [escape_text(line) for line in footer]
        with open(self.log_path, "w", errors="replace") as fh:
            fh.write("\n".join(header) + "\n")
            if outcome is not None:
                for title, p in (("stdout", outcome.stdout_path), ("stderr", outcome.stderr_path)):
                    fh.write(f"\n===== system {title} =====\n")
                    try:
                        fh.write(Path(p).read_text(errors="replace"))
                    except OSError as exc:
                        fh.write(f"(unreadable: {exc})\n")
            fh.write("\n===== harness =====\n" + "\n".join(footer) + "\n")
        return self.log_path

    # readers

    def config(self) -> RunConfig:
        """``config.yaml``, validated (an earlier version's reads as the current one); RunDirError naming the file
        and field when it is missing, unreadable or invalid."""
        return read_config(self.path)[0]

    def metrics(self) -> RunMetrics:
        """``metrics.json``, validated; RunDirError naming the file and field."""
        return read_metrics(self.path)[0]

    def frames(self, *, poses: bool = True) -> FrameTable:
        """``frames.csv`` (with ``poses``: joined with ``trajectory.tum``), parsed once per process and shared:
        the arrays are read-only. TrajectoryError when the file is missing or lacks a timestamp or state column."""
        return _FRAMES.get(self.path, poses)

    def dataset_path(self) -> str | None:
        """The dataset directory the run read (config.yaml ``dataset.path``); None without a readable config."""
        try:
            return self.config().dataset.path
        except RunDirError:
            return None

    def trajectory(self) -> Trajectory:
        """``trajectory.tum``: every frame with a valid pose, world-from-camera (metres, seconds); empty when the
        run tracked nothing. TrajectoryError when it is missing or unreadable."""
        return _read_tum_or_empty(self.trajectory_path)

    def keyframes(self) -> Trajectory | None:
        """``keyframes.tum``: the system's keyframe poses, world-from-camera; None when it reported none."""
        return _read_tum_or_empty(self.keyframes_path) if self.keyframes_path.is_file() else None

    def points(self) -> tuple[np.ndarray, np.ndarray | None] | None:
        """``points.ply``: (N,3) map points in the run's world frame (metres) and (N,3) uint8 colours or None;
        None when the run has no points file. HarnessError when it is unreadable."""
        return read_ply(self.points_path) if self.points_path.is_file() else None

    def system_output(self) -> str | None:
        """The system's stdout and stderr: the sections of log.txt, else work/stdout.log and work/stderr.log;
        None when neither is there."""
        if self.log_path.is_file():
            return "\n".join(_SYSTEM_LOG.findall(self.log_path.read_text(errors="replace")))
        parts = [p.read_text(errors="replace") for p in (self.work_path / "stdout.log", self.work_path / "stderr.log")
                 if p.is_file()]  # fmt: skip
        return "\n".join(parts) if parts else None

    def log_tail(self, n_lines: int = 20) -> tuple[Path | None, str]:
        """The last ``n_lines`` lines of the run's log (``log.txt``, ``*.log``, ``stderr*`` or ``stdout*``, here or
        in ``work/``), from the first such file that has any."""
        candidates: list[Path] = []
        for pattern in (LOG, "*.log", "stderr*", "stdout*", f"{WORK}/*.log", f"{WORK}/std*"):
            candidates += [p for p in sorted(self.path.glob(pattern)) if p.is_file() and p not in candidates]
        for path in candidates:
            try:
                lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
            except OSError:
                continue
            if lines:
                return path, "\n".join(lines[-n_lines:])
        return (candidates[0] if candidates else None), ""

    def validate(self) -> tuple[RunConfig, RunMetrics]:
        """:func:`validate_run_dir` of this folder."""
        return validate_run_dir(self.path)


def read_config(run_dir: Path) -> tuple[RunConfig, dict[str, Any]]:
    """A run directory's config.yaml, validated, with the mapping it was read from; RunDirError naming the file
    (and the field) when it is missing, unreadable or invalid."""
    from harness.formats.yamlio import load_yaml_text

    path = Path(run_dir) / CONFIG
    data = load_yaml_text(_read_text(path), path, RunDirError)
    return validated(RunConfig, data, RunDirError, file=path), data


def read_metrics(run_dir: Path) -> tuple[RunMetrics, dict[str, Any]]:
    """A run directory's metrics.json, validated, with the mapping it was read from; RunDirError naming the file
    (and the field) when it is missing, unreadable or invalid."""
    path = Path(run_dir) / METRICS
    try:
        data = json.loads(_read_text(path))
    except ValueError as exc:
        raise RunDirError(f"unreadable: {exc}", file=path) from None
    return validated(RunMetrics, data, RunDirError, file=path), data


def validate_run_dir(run_dir: Path) -> tuple[RunConfig, RunMetrics]:
    """Check ``run_dir`` against the schema; raise :class:`RunDirError` naming the file and field on a violation."""
    folder = RunFolder(Path(run_dir))
    for name in REQUIRED_FILES:
        if not (folder.path / name).is_file():
            raise RunDirError("required file missing", file=folder.path / name)
    config, _ = read_config(folder.path)
    metrics, _ = read_metrics(folder.path)
    path = folder.frames_path
    try:
        header, cols = frame_columns(path)
    except HarnessError as exc:
        raise RunDirError(exc.message, file=path, field=exc.field) from None
    if tuple(header[: len(FRAME_COLUMNS)]) != FRAME_COLUMNS:
        raise RunDirError("wrong leading columns", file=path, expected=",".join(FRAME_COLUMNS))
    n_rows = len(cols["timestamp"])
    if n_rows != metrics.n_frames:
        raise RunDirError(f"{n_rows} rows but n_frames = {metrics.n_frames}", file=path)
    for i, (state, valid) in enumerate(zip(cols["state"], cols["pose_valid"])):
        if state not in FRAME_STATES:
            raise RunDirError(f"row {i + 1}: state '{state}'", file=path, field="state",
                              expected=", ".join(FRAME_STATES))  # fmt: skip
        if valid not in ("0", "1"):
            raise RunDirError(f"row {i + 1}: pose_valid '{valid}'", file=path, field="pose_valid",
                              expected="0 or 1")  # fmt: skip
    n_valid = cols["pose_valid"].count("1")
    n_traj = sum(1 for line in folder.trajectory_path.read_text().splitlines() if line.strip())
    if n_traj != n_valid or n_valid != metrics.n_tracked:
        raise RunDirError(
            f"{n_traj} trajectory poses, {n_valid} valid frames, n_tracked {metrics.n_tracked}: must agree",
            file=folder.trajectory_path,
        )
    return config, metrics


@dataclass(frozen=True)
class FramesCacheInfo:
    """How often run frames were parsed (``parses``) and served from the cache (``hits``) in this process."""

    parses: int
    hits: int
    size: int


def frames_cache_info() -> FramesCacheInfo:
    """The frames cache's counts (for tests and for measuring a report)."""
    return _FRAMES.info()


_Stamp = tuple[int, int, int] | None


def _stamp(path: Path) -> _Stamp:
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size, st.st_ino


class _FramesCache:
    """Parsed frames by (folder, poses), each with the stamps of the files it was read from; the least recently
    used entries beyond ``max_size`` are dropped."""

    def __init__(self, max_size: int = 512) -> None:
        self.max_size = max_size
        self._entries: OrderedDict[tuple[str, bool], tuple[tuple[_Stamp, _Stamp], FrameTable]] = OrderedDict()
        self._lock = threading.Lock()
        self.parses = self.hits = 0

    def get(self, run_dir: Path, poses: bool) -> FrameTable:
        key = (str(run_dir.resolve()), poses)
        stamps = (_stamp(run_dir / FRAMES), _stamp(run_dir / TRAJECTORY) if poses else None)
        with self._lock:
            entry = self._entries.get(key)
            if entry is not None and entry[0] == stamps and stamps[0] is not None:
                self._entries.move_to_end(key)
                self.hits += 1
                return entry[1]
        table = _read_only(read_run_frames(run_dir, poses=poses))
        with self._lock:
            self.parses += 1
            self._entries[key] = (stamps, table)
            self._entries.move_to_end(key)
            while len(self._entries) > self.max_size:
                self._entries.popitem(last=False)
        return table

    def info(self) -> FramesCacheInfo:
        with self._lock:
            return FramesCacheInfo(self.parses, self.hits, len(self._entries))


_FRAMES = _FramesCache()


def _read_only(table: FrameTable) -> FrameTable:
    """``table`` with every array made read-only: it is shared by every reader of the run in this process."""
    arrays = [table.index, table.timestamps_s, table.state, table.segment, table.positions, table.quat_xyzw,
              table.n_tracked_points, table.process_ms, table.reported_valid, *table.extra.values()]  # fmt: skip
    for a in arrays:
        if a is not None:
            a.setflags(write=False)
    return table


def _read_tum_or_empty(path: Path) -> Trajectory:
    """A TUM file the run wrote; an empty file (nothing tracked) is an empty trajectory."""
    if path.is_file() and not path.read_text().strip():
        return Trajectory(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))
    return read_tum(path)


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise RunDirError(f"unreadable: {os_error_line(exc)}", file=exc.filename or path) from None
    except UnicodeDecodeError as exc:
        raise RunDirError(f"unreadable: {exc}", file=path) from None


def _write_json(path: Path, data: dict[str, Any]) -> Path:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False, default=_json_default) + "\n")
    tmp.replace(path)
    return path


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
