"""One lock for "compute once, share with every process": an exclusive advisory lock on a file beside the result,
and the same lock held on a directory to say "a live process is still writing this" (released when it dies)."""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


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
