"""A per-sequence table computed once per dataset identity and settings, cached under the harness cache."""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from harness import settings as harness_settings
from harness.appearance.pipeline import APPEARANCE_CSV, run_appearance
from harness.appearance.settings import CONVENTIONS_VERSION, AppearanceSettings
from harness.appearance.table import AppearanceTable, read_appearance_csv
from harness.datasets.sequence import Sequence
from harness.filelock import exclusive_lock, lock_file, remove_stale_temporaries, temporary_prefix
from harness.formats.entry_checksum import verify_entry, write_checksum
from harness.progress import ProgressFn

log = logging.getLogger(__name__)


def _content_stamp(seq: Sequence) -> str:
    """A hash of the size and modification time of the files behind the selected frames (the image files of a
    folder source, else the source file itself), so a regenerated or replaced dataset is never served stale."""
    files = getattr(seq.source, "files", None)
    paths = [files[int(i)] for i in seq.source_indices] if files is not None else [Path(seq.source.path)]
    h = hashlib.sha256()
    for path in paths:
        try:
            st = os.stat(path)
        except OSError:
            continue
        h.update(f"{path}:{st.st_size}:{st.st_mtime_ns};".encode())
    return h.hexdigest()


def dataset_identity(seq: Sequence) -> dict[str, object]:
    """What identifies the images of ``seq``: the resolved source path, the size and mtime of its files, the frame
    count, a hash of the timestamps, the calibration of the images it yields and its transforms (count) and grey
    flag."""
    t = np.ascontiguousarray(seq.timestamps_s, dtype=np.float64)
    return {
        "source": str(Path(seq.source.path).resolve()),
        "content": _content_stamp(seq),
        "n_frames": len(t),
        "timestamps_sha256": hashlib.sha256(t.tobytes()).hexdigest(),
        "calibration": seq.calibration.to_dict(),
        "n_transforms": len(seq.transforms),
        "grey": seq.grey_output,
    }


def cache_key(seq: Sequence, settings: AppearanceSettings) -> str:
    """16 hex digits hashing the dataset identity, the settings and the conventions version."""
    payload = {
        "conventions_version": CONVENTIONS_VERSION,
        "dataset": dataset_identity(seq),
        "settings": settings.model_dump(mode="json"),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


def cache_dir(seq: Sequence, settings: AppearanceSettings, cache_root: Path | None = None) -> Path:
    root = Path(cache_root) if cache_root is not None else harness_settings.cache_root()
    return root / "appearance" / cache_key(seq, settings)


def cached_statistics(
    seq: Sequence,
    settings: AppearanceSettings | None = None,
    cache_root: Path | None = None,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> AppearanceTable:
    """The appearance table of ``seq`` under ``settings`` (default: the paper's, fps 10, skip 30), computed on first
    use and then read from ``<cache_root>/appearance/<key>/appearance.csv`` (default root:
    harness.settings.cache_root()).

    The directory is written completely in a temporary sibling and renamed into place, so an interrupted run never
    leaves a partial table behind; concurrent first uses wait on a lock file beside it and compute it once. The
    entry carries a checksum (:mod:`harness.formats.entry_checksum`): one changed or damaged on disk since (a value
    edited in appearance.csv, a file cut short) is computed again, with a warning. For per-frame joins to a SLAM
    run use ``AppearanceSettings(fps=None, skip=0)``.
    """
    settings = settings or AppearanceSettings()
    final = cache_dir(seq, settings, cache_root)
    if _sound_entry(final, warn=False):  # a changed entry is reported once, below, when it is replaced
        log.info("appearance cache hit: %s", final)
        return read_appearance_csv(final / APPEARANCE_CSV)
    with exclusive_lock(lock_file(final)):  # concurrent first uses compute it once
        if _sound_entry(final):
            log.info("appearance cache hit after waiting: %s", final)
            return read_appearance_csv(final / APPEARANCE_CSV)
        remove_stale_temporaries(final)  # of this entry, and of others whose writer died
        tmp = Path(tempfile.mkdtemp(prefix=temporary_prefix(final) + "-", dir=final.parent))
        try:
            result = run_appearance(seq, settings, tmp, workers=workers, progress=progress)
            (tmp / "identity.json").write_text(json.dumps(dataset_identity(seq), indent=2) + "\n")
            write_checksum(tmp)
            if final.is_dir():  # an entry of the older layout (frames.csv), or one left without its table
                shutil.rmtree(final, ignore_errors=True)
            os.rename(tmp, final)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    log.info("appearance table cached: %s", final)
    return result.table



def _sound_entry(entry: Path, warn: bool = True) -> bool:
    """Whether the cache entry ``entry`` holds its table and matches its checksum; a changed or damaged one is
    reported with ``warn`` (it is then computed again)."""
    if not (entry / APPEARANCE_CSV).is_file():
        return False
    problem = verify_entry(entry)
    if problem is not None and warn:
        log.warning("appearance cache entry %s changed on disk since it was written (%s): computing it again",
                    entry, problem)
    return problem is None
