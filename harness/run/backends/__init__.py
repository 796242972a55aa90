"""The backends that execute a runner's :class:`harness.run.contract.ExecRequest`, beside the contract they
implement: ``local`` (a child process, :mod:`.local`) and ``docker`` (a container, :mod:`.docker`), with the guard
that kills a run when the harness dies (:mod:`.guard`); and their selection by name."""

from __future__ import annotations

from harness.errors import RunnerError
from harness.run.contract import Backend

BACKEND_NAMES = ("local", "docker")


def get_backend(name: str) -> Backend:
    """The backend called ``name``; an unknown name raises RunnerError listing the valid ones."""
    if name == "local":
        from harness.run.backends.local import LocalBackend

        return LocalBackend()
    if name == "docker":
        from harness.run.backends.docker import DockerBackend

        return DockerBackend()
    raise RunnerError(f"unknown backend '{name}'", field="backend", expected=" or ".join(BACKEND_NAMES))
