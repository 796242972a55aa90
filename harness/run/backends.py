"""Backend selection by name (``local`` child process, ``docker`` container)."""

from __future__ import annotations

from harness.errors import RunnerError
from harness.run.contract import Backend

BACKEND_NAMES = ("local", "docker")


def get_backend(name: str) -> Backend:
    """The backend called ``name``; an unknown name raises RunnerError listing the valid ones."""
    if name == "local":
        from harness.backends.local import LocalBackend

        return LocalBackend()
    if name == "docker":
        from harness.backends.docker import DockerBackend

        return DockerBackend()
    raise RunnerError(f"unknown backend '{name}'", field="backend", expected=" or ".join(BACKEND_NAMES))
