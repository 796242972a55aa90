"""A run dies with its harness: the guard that ends a system when the process that started it dies first.

Two mechanisms, both armed before the system runs:

- the system's first process gets a parent-death signal (``prctl(PR_SET_PDEATHSIG, SIGKILL)``, set between fork
  and exec by :func:`die_with_parent`), so it is killed the instant its harness dies, however that happens;
- a small guard process (``python -m harness.run.backends.guard``, in its own session) holds the read end of a pipe
  whose write end only the harness has. It is told the process group or container of the run; when the pipe
  closes without ``done`` (the harness was SIGKILLed, crashed, or was killed by the OOM killer) it SIGKILLs that
  group and force-removes that container, which reaches what the parent-death signal cannot: grandchildren and
  containers, which belong to the Docker engine.

The guard ignores SIGINT and SIGHUP (a Ctrl-C in the terminal is the harness's to handle) and exits as soon as the
pipe closes.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Any

log = logging.getLogger(__name__)

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _libc() -> ctypes.CDLL | None:
    try:
        return ctypes.CDLL(None, use_errno=True)
    except OSError:  # pragma: no cover - a libc is always there on Linux
        return None


_LIBC = _libc()


def die_with_parent() -> Callable[[], None]:
    """A ``preexec_fn`` that makes the child receive SIGKILL when this process (the forking thread) dies; a parent
    already gone by then (the race between fork and prctl) ends the child at once."""
    parent = os.getpid()
    libc = _LIBC

    def preexec() -> None:
        if libc is not None and sys.platform.startswith("linux"):
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent:
            os._exit(1)

    return preexec


def _guard_env() -> dict[str, str]:
    """This environment, with the directory this harness package is imported from first on PYTHONPATH."""
    import harness

    root = str(Path(harness.__file__).resolve().parents[1])
    path = os.environ.get("PYTHONPATH")
    return {**os.environ, "PYTHONPATH": root + (os.pathsep + path if path else "")}


class DeathGuard:
    """The guard process of one run (a context manager): :meth:`watch_group` and :meth:`watch_container` tell it
    what to end if this process dies; leaving the block normally or by an exception disarms it (the caller has
    ended the run itself by then)."""

    def __init__(self) -> None:
        self._proc: subprocess.Popen[bytes] | None = None
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "harness.run.backends.guard"], stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, env=_guard_env(),
            )  # fmt: skip
        except OSError as exc:  # the parent-death signal still ends the system's first process
            log.warning("no guard process (%s): a SIGKILL of the harness may leave the system's children", exc)

    def _send(self, line: str) -> None:
        if self._proc is None or self._proc.stdin is None:
            return
        try:
            self._proc.stdin.write(line.encode() + b"\n")
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError) as exc:
            log.warning("the guard process is gone (%s)", exc)

    def watch_group(self, pgid: int) -> None:
        """SIGKILL process group ``pgid`` should this process die."""
        self._send(f"group {int(pgid)}")

    def watch_container(self, container_id: str) -> None:
        """Force-remove container ``container_id`` should this process die (on the engine
        :func:`harness.docker_engine.docker_host` names, the one the docker backend uses)."""
        self._send(f"container {container_id}")

    def disarm(self) -> None:
        """The run ended under this process's control: the guard exits without touching anything."""
        if self._proc is None:
            return
        self._send("done")
        if self._proc.stdin is not None:
            try:
                self._proc.stdin.close()
            except OSError:
                pass
        try:
            self._proc.wait(timeout=5)
        except subprocess.TimeoutExpired:  # pragma: no cover - it exits on EOF
            self._proc.kill()
            self._proc.wait()
        self._proc = None

    def __enter__(self) -> DeathGuard:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.disarm()


def _engine() -> object | None:
    """A low-level client of the engine the docker backend uses (made when a container is announced, so that
    removing it on the harness's death takes no import time), or None when none can be made."""
    try:
        import docker

        from harness.docker_engine import docker_host

        return docker.APIClient(base_url=docker_host())
    except Exception:  # no engine to reach: nothing this process could remove
        return None


def _end(groups: list[int], containers: list[str], api: Any) -> None:
    for pgid in groups:
        try:
            os.killpg(pgid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    for cid in containers if api is not None else []:
        try:
            api.remove_container(cid, force=True)
        except Exception:  # already gone, or the engine went away
            continue


def main() -> None:
    """Read ``group N`` / ``container ID`` / ``done`` lines from stdin until EOF; without ``done``, end them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    groups: list[int] = []
    containers: list[str] = []
    api: Any = None
    for raw in sys.stdin.buffer:
        word, _, arg = raw.decode(errors="replace").strip().partition(" ")
        if word == "done":
            return
        if word == "group" and arg.isdigit():
            groups.append(int(arg))
        elif word == "container" and arg:
            containers.append(arg)
            api = api or _engine()
    _end(groups, containers, api)


if __name__ == "__main__":
    main()
