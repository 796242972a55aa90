"""The orphan check: every process this test session started (found by a token in its environment, which children
inherit and which survives re-parenting to init) must be gone when the test that started it ends."""

from __future__ import annotations

import os
import time
import uuid
from pathlib import Path

#: The environment variable carrying this session's token (set once, inherited by every child).
TOKEN_VAR = "HARNESS_TEST_SESSION"
#: Processes that may outlive a test by design: the Docker engine a fixture starts for the whole session, and the
#: helper multiprocessing starts once per session (it ends with the session).
LONG_LIVED = ("dockerd", "containerd", "multiprocessing.resource_tracker", "multiprocessing.forkserver")


def session_token() -> str:
    """This session's token, set in os.environ on first use."""
    return os.environ.setdefault(TOKEN_VAR, uuid.uuid4().hex)


def session_processes(token: str) -> dict[int, str]:
    """pid -> command line of every live process (not zombie) carrying ``token``, except this one."""
    needle = f"{TOKEN_VAR}={token}".encode()
    found: dict[int, str] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if needle not in (entry / "environ").read_bytes().split(b"\0"):
                continue
            if (entry / "stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
                continue
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
        except (OSError, IndexError):
            continue
        if not any(name in cmd for name in LONG_LIVED):
            found[int(entry.name)] = cmd
    return found


def left_running(token: str, before: set[int], wait_s: float = 3.0) -> dict[int, str]:
    """The processes carrying ``token`` that were not in ``before`` and are still alive after ``wait_s``."""
    deadline = time.monotonic() + wait_s
    while True:
        extra = {pid: cmd for pid, cmd in session_processes(token).items() if pid not in before}
        if not extra or time.monotonic() >= deadline:
            return extra
        time.sleep(0.1)
