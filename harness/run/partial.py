"""Unfinished run folders: a run is written under a hidden ``.<run_id>.partial`` name that its process holds an
exclusive ``flock`` on until the folder is renamed into place. A ``.partial`` folder nobody holds was left by a
harness that died (SIGKILL, a crash, a dead pool worker): :func:`reclaim_partials` removes it."""

from __future__ import annotations

import logging
import os
import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from harness.filelock import lock_now

log = logging.getLogger(__name__)

PARTIAL_SUFFIX = ".partial"
#: A folder this young may be one whose process has created it and not yet locked it (seconds).
MIN_AGE_S = 1.0
#: Where run folders sit below a run root: ``SYSTEM/DATASET/RUN`` (a run root) and ``runs/SYSTEM/DATASET/RUN`` (a
#: sweep folder).
PATTERNS = (f"*/*/.*{PARTIAL_SUFFIX}", f"*/*/*/.*{PARTIAL_SUFFIX}")


def partial_name(run_id: str) -> str:
    """The hidden name of run ``run_id``'s folder while it is written."""
    return f".{run_id}{PARTIAL_SUFFIX}"


#: The unfinished run folders this process is writing now (for :func:`remove_held`).
_HELD: set[Path] = set()


@contextmanager
def claimed_partial(path: Path) -> Iterator[Path]:
    """Create the folder ``path`` (parents too) and hold its lock for the block (the folder may be renamed inside
    it: the lock follows the folder)."""
    path.mkdir(parents=True)
    fd = lock_now(path)
    _HELD.add(path)
    try:
        yield path
    finally:
        _HELD.discard(path)
        if fd is not None:
            os.close(fd)


def remove_held() -> None:
    """Delete the unfinished run folders this process is writing (a process told to die, which skips the
    ``finally`` that normally does it; best effort)."""
    for path in list(_HELD):
        shutil.rmtree(path, ignore_errors=True)


def stale_partials(root: Path) -> list[Path]:
    """The ``.partial`` folders under ``root`` that no live process holds (older than :data:`MIN_AGE_S`)."""
    root = Path(root)
    if not root.is_dir():
        return []
    found: list[Path] = []
    now = time.time()
    for pattern in PATTERNS:
        for path in root.glob(pattern):
            try:
                if not path.is_dir() or now - path.stat().st_mtime < MIN_AGE_S:
                    continue
            except OSError:
                continue
            fd = lock_now(path)
            if fd is None:
                continue  # a live run, or gone in between
            os.close(fd)
            found.append(path)
    return sorted(found)


def reclaim_partials(root: Path) -> list[Path]:
    """Remove the stale ``.partial`` folders under ``root`` (each re-checked under its lock); returns them."""
    removed = []
    for path in stale_partials(root):
        fd = lock_now(path)
        if fd is None:
            continue
        try:
            shutil.rmtree(path, ignore_errors=True)
        finally:
            os.close(fd)
        if not path.exists():
            removed.append(path)
    if removed:
        log.warning("removed %d unfinished run folder(s) left by a harness that was killed: %s", len(removed),
                    ", ".join(str(p) for p in removed))  # fmt: skip
    return removed
