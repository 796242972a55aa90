"""Helpers the published multi-camera layouts share (ROVER, FoMo, TartanAir, BotanicGarden, FinnForest): choosing a
camera, image folders checked against their lists, 4x4 extrinsics from parsed YAML, ground-truth positions sampled at
the image times. Their files are parsed in :mod:`harness.formats`."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from harness.datasets._common import IMAGE_SUFFIXES
from harness.errors import DatasetError
from harness.types.trajectory import Trajectory

#: ground-truth positions are interpolated at an image time only between two fixes at most this far apart (s)
MAX_GT_GAP_S = 1.0


def choose_camera(cameras: dict[str, Any], chosen: str | None, default: str, path: Path) -> str:
    """The camera name to read: ``chosen`` (must be one of ``cameras``) or ``default`` (or the first present)."""
    if chosen is not None:
        if chosen not in cameras:
            raise DatasetError(f"unknown camera '{chosen}'", file=path, field="camera",
                               expected="one of: " + ", ".join(cameras))
        return chosen
    return default if default in cameras else next(iter(cameras))


def natural_key(p: Path) -> tuple[int, str]:
    """Sort key: the last integer in the file name (``frame_12.tiff`` -> 12), then the name."""
    nums = re.findall(r"\d+", p.stem)
    return (int(nums[-1]) if nums else -1, p.name)


def images_in(folder: Path) -> list[Path]:
    """Image files of ``folder`` in natural order; DatasetError when the folder is missing or holds none."""
    if not folder.is_dir():
        raise DatasetError("camera folder not found", file=folder)
    files = sorted((p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
                   key=natural_key)
    if not files:
        raise DatasetError("camera folder holds no images", file=folder, expected="*.png / *.tiff / *.jpg")
    return files


def files_for_list(folder: Path, names: list[str], listed_in: Path) -> list[Path]:
    """The files a list names, resolved in ``folder``; a folder with fewer images than its list is refused."""
    files = [folder / Path(n).name for n in names]
    on_disk = {p.name for p in folder.iterdir()} if folder.is_dir() else set()
    missing = [f for f in files if f.name not in on_disk]
    if missing:
        raise DatasetError(
            f"camera folder has {len(files) - len(missing)} of the {len(files)} images its list names "
            f"(first missing: {missing[0].name})",
            file=listed_in, expected=f"every listed image in {folder}",
            hint="re-extract the sequence, or remove the missing frames from the list")
    return files


def match_count(files: list[Path], n_times: int, folder: Path, listed_in: Path) -> None:
    """Refuse a camera folder whose image count differs from its timestamp list."""
    if len(files) != n_times:
        fewer = "fewer" if len(files) < n_times else "more"
        raise DatasetError(f"camera folder {folder.name} has {len(files)} images, {fewer} than the {n_times} "
                           "timestamps of its list", file=listed_in,
                           expected=f"one timestamp per image of {folder}")


def matrix4(data: dict, key: str, path: Path) -> np.ndarray:
    """A 4x4 transform stored under ``key`` as an OpenCV matrix mapping, a nested list or 16 numbers."""
    if key not in data:
        raise DatasetError("extrinsic missing", file=path, field=key, expected="a 4x4 transform")
    value = data[key]
    raw = value.get("data") if isinstance(value, dict) else value
    try:
        arr = np.asarray(raw, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise DatasetError("not numeric", file=path, field=key, expected="a 4x4 transform") from None
    if arr.size == 12:
        arr = np.concatenate([arr, [0.0, 0.0, 0.0, 1.0]])
    if arr.size != 16:
        raise DatasetError(f"has {arr.size} numbers", file=path, field=key, expected="16 (4x4 row-major)")
    return arr.reshape(4, 4)


def positions_at(times_s: np.ndarray, pos_t: np.ndarray, pos_xyz: np.ndarray,
                 max_gap_s: float = MAX_GT_GAP_S) -> Trajectory:
    """Position-only ground truth sampled at the image times ``times_s`` (linear between the two nearest fixes;
    times outside the fixes, or in a gap longer than ``max_gap_s``, are left out)."""
    order = np.argsort(pos_t, kind="stable")
    pt, px = pos_t[order], pos_xyz[order]
    j = np.searchsorted(pt, times_s)
    ok = (j > 0) & (j < len(pt))
    jj = np.clip(j, 1, len(pt) - 1)
    gap = pt[jj] - pt[jj - 1]
    ok &= gap <= max_gap_s
    exact = np.isin(times_s, pt)
    ok |= exact
    w = np.where(gap > 0, (times_s - pt[jj - 1]) / np.where(gap > 0, gap, 1.0), 0.0)
    xyz = px[jj - 1] + w[:, None] * (px[jj] - px[jj - 1])
    xyz[exact] = px[np.searchsorted(pt, times_s[exact])]
    return Trajectory.from_positions(times_s[ok], xyz[ok], positions_only=True)


def find_first(candidates: list[Path]) -> Path | None:
    """The first existing file of ``candidates``."""
    return next((c for c in candidates if c.is_file()), None)
