"""One lock for "compute once, share with every process": an exclusive advisory lock on a file beside the result,
and the same lock held on a directory to say "a live process is still writing this" (released when it dies).

A cache entry ``DIR/NAME`` (a folder or a file) is written as a temporary sibling ``DIR/.NAME.tmp<unique>`` while its
writer holds the lock file ``DIR/.NAME.lock`` (:func:`lock_file`), then renamed into place. A temporary whose lock
nobody holds was left by a writer that died (SIGKILL, a crash): :func:`remove_stale_temporaries` deletes it."""

from __future__ import annotations

import fcntl
import logging
import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

log = logging.getLogger(__name__)

#: What follows an entry's name (and a dot) in the name of its temporaries.
TEMPORARY_MARK = "tmp"


@contextmanager
def exclusive_lock(path: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``path`` (created, parents too) for the block: another process entering the
    same block waits until this one leaves it. Callers check for the result again once inside."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield


def lock_now(path: Path) -> int | None:
    """An open descriptor of ``path`` (a file or a directory) holding its exclusive ``flock``, or None when another
    process holds it (or ``path`` is gone). The lock lasts until the descriptor is closed or the process dies."""
    try:
        fd = os.open(path, os.O_RDONLY if os.path.isdir(path) else os.O_RDWR)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def lock_file(target: Path) -> Path:
    """The lock file a writer of the cache entry ``target`` holds: ``.<name>.lock`` beside it."""
    return target.parent / f".{target.name}.lock"


def temporary_prefix(target: Path) -> str:
    """The start of the name of every temporary of ``target`` (``.<name>.tmp``; the writer appends something
    unique: its pid, or ``-`` and the random part ``tempfile`` adds)."""
    return f".{target.name}.{TEMPORARY_MARK}"


def remove_stale_temporaries(target: Path) -> list[Path]:
    """Delete the temporaries beside ``target`` left by writers that died; call it holding ``lock_file(target)``.

    Those of ``target`` itself are all stale (its writers hold that lock); those of a sibling entry are deleted
    while holding that entry's lock (a live writer holds it, so its temporary is left alone; one whose lock file is
    gone is left too). Returns the paths removed."""
    removed: list[Path] = []
    mark = f".{TEMPORARY_MARK}"
    for stale in sorted(target.parent.glob(f".*{mark}*")):
        head, sep, unique = stale.name[1:].rpartition(mark)
        if not sep or not head or "." in unique:
            continue
        entry = target.parent / head
        fd = None if entry == target else lock_now(lock_file(entry))
        if entry != target and fd is None:
            continue  # being written now by another process
        try:
            log.warning("removing %s, left by a process killed while writing it", stale)
            if stale.is_dir() and not stale.is_symlink():
                shutil.rmtree(stale, ignore_errors=True)
            else:
                stale.unlink(missing_ok=True)
        finally:
            if fd is not None:
                os.close(fd)
        if not stale.exists():
            removed.append(stale)
    return removed
