"""Finding and talking to the Docker engine the harness uses.

The engine is found, in order, through ``$DOCKER_HOST``, the private engine that ``.ci/docker-engine.sh`` starts
(socket ``$HARNESS_DOCKER_DIR/docker.sock``, default ``/tmp/harness-docker/docker.sock``) and the system socket
``/var/run/docker.sock``. Every failure to reach it is a :class:`~harness.errors.DockerError` that says how to
start one.
"""

from __future__ import annotations

import logging
import os
import subprocess
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

from harness.errors import DockerError

if TYPE_CHECKING:
    import docker

log = logging.getLogger(__name__)

DEFAULT_STATE_DIR = Path("/tmp/harness-docker")
SYSTEM_SOCKET = Path("/var/run/docker.sock")
ENGINE_SCRIPT = Path(__file__).resolve().parents[1] / ".ci" / "docker-engine.sh"
BASE_IMAGE = "debian:bookworm"

#: Labels put on every image ``harness build`` makes.
LABEL_SYSTEM = "org.forest-slam-harness.system"
LABEL_REF = "org.forest-slam-harness.upstream-ref"
LABEL_VERSION = "org.forest-slam-harness.version"
LABEL_SOURCE = "org.forest-slam-harness.source"


def state_dir() -> Path:
    """The private engine's state directory: ``$HARNESS_DOCKER_DIR`` or ``/tmp/harness-docker``."""
    env = os.environ.get("HARNESS_DOCKER_DIR")
    return Path(env) if env else DEFAULT_STATE_DIR


def private_socket() -> Path:
    return state_dir() / "docker.sock"


def docker_host() -> str | None:
    """The engine address to use: ``$DOCKER_HOST``, else the private socket, else the system socket, else None."""
    env = os.environ.get("DOCKER_HOST")
    if env:
        return env
    for sock in (private_socket(), SYSTEM_SOCKET):
        if sock.is_socket():
            return f"unix://{sock}"
    return None


_HINT = (
    "start the private engine with `.ci/docker-engine.sh` (then export the DOCKER_HOST line it prints) "
    "or point DOCKER_HOST at a running engine"
)


def connect(base_url: str | None = None, timeout_s: float = 60.0) -> docker.DockerClient:
    """A client connected to the engine (pinged); :class:`DockerError` when no engine answers."""
    try:
        import docker
        from docker.errors import DockerException
    except ImportError as exc:  # pragma: no cover - docker is a core dependency
        raise DockerError("the 'docker' Python package is not installed", hint="pip install docker") from exc
    url = base_url or docker_host()
    if url is None:
        raise DockerError(
            f"no Docker engine found: DOCKER_HOST is unset and neither {private_socket()} nor {SYSTEM_SOCKET} exists",
            hint=_HINT,
        )
    try:
        client = docker.DockerClient(base_url=url, timeout=int(timeout_s))
        client.ping()
    except DockerException as exc:
        raise DockerError(f"the Docker engine at {url} does not answer: {exc}", hint=_HINT) from None
    except Exception as exc:  # requests/urllib3 connection errors
        raise DockerError(f"the Docker engine at {url} does not answer: {exc}", hint=_HINT) from None
    return client


@lru_cache(maxsize=4)
def _cached_client(url: str) -> docker.DockerClient:
    return connect(url)


def client() -> docker.DockerClient:
    """A cached, pinged client for :func:`docker_host` (raises :class:`DockerError` when unreachable)."""
    url = docker_host()
    if url is None:
        return connect(None)  # raises with the explanation
    return _cached_client(url)


def engine_available() -> str | None:
    """None when an engine answers, else the reason it does not (for ``harness systems`` and test skips)."""
    try:
        client()
    except DockerError as exc:
        return str(exc)
    return None


def start_private_engine(script: Path = ENGINE_SCRIPT, timeout_s: float = 900.0) -> str:
    """Run ``.ci/docker-engine.sh`` (install docker.io/debootstrap if missing, start the private dockerd, create
    the base image) and set ``DOCKER_HOST`` in this process; return the DOCKER_HOST URL.

    Raises :class:`DockerError` with the script's last output lines when it fails."""
    if not script.is_file():
        raise DockerError("engine start script not found", file=script, hint="run from a checkout of the harness")
    try:
        proc = subprocess.run(
            ["bash", str(script)], capture_output=True, text=True, timeout=timeout_s, env=dict(os.environ)
        )
    except subprocess.TimeoutExpired:
        raise DockerError(f"engine start script did not finish within {timeout_s:.0f} s", file=script) from None
    if proc.returncode != 0:
        tail = " | ".join((proc.stderr or proc.stdout).strip().splitlines()[-5:])
        raise DockerError(f"engine start script failed with exit code {proc.returncode}: {tail}", file=script)
    lines = [ln for ln in proc.stdout.strip().splitlines() if ln.startswith("DOCKER_HOST=")]
    if not lines:
        raise DockerError("engine start script printed no DOCKER_HOST line", file=script)
    url = lines[-1].split("=", 1)[1]
    os.environ["DOCKER_HOST"] = url
    _cached_client.cache_clear()
    return url


def image_present(tag: str) -> bool:
    """True when ``tag`` exists in the engine (False when absent; DockerError when the engine is unreachable)."""
    from docker.errors import ImageNotFound

    try:
        client().images.get(tag)
    except ImageNotFound:
        return False
    return True


def image_labels(tag: str) -> dict[str, str] | None:
    """The labels of image ``tag``, or None when it does not exist."""
    from docker.errors import ImageNotFound

    try:
        img = client().images.get(tag)
    except ImageNotFound:
        return None
    return dict(img.labels or {})
