"""The docker backend: a runner's :class:`~harness.run.contract.ExecRequest` executed in a throw-away container.

Isolation: ``network_mode="none"`` (loopback only); ``workdir`` bind-mounted read-write at ``/harness/work`` and
every ``ro_paths`` entry read-only at ``/harness/in/<n>-<name>`` (or below ``/harness/work`` when it lies inside the
work directory): neutral paths, so that a host path under a directory the container user cannot enter (a data root
in ``/root``, mode 0700 in the image too) works. Host paths in ``argv`` and ``env`` are rewritten to the container's
(:class:`PathMap`); a non-root user (the workdir owner's uid:gid, or 1000:1000 when the owner is root, with the
workdir opened for writing);
``mem_limit`` with an equal ``memswap_limit`` (no swap), ``nano_cpus``, ``pids_limit``; a tiny init (tini) as
PID 1 so signals and zombies behave as on the host. A wall-clock timeout kills the container (``timed_out``); the
kernel's OOM kill is read from the container state ``OOMKilled`` (``oom``). stdout and stderr are saved separately
to ``workdir/stdout.log`` and ``workdir/stderr.log``. The container is removed afterwards in every case, including
an exception or Ctrl-C in the harness.
"""

from __future__ import annotations

import logging
import os
import re
import stat
import threading
import time
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Any

from harness.errors import DockerError, RunnerError
from harness.run.backends.guard import DeathGuard
from harness.run.contract import ExecOutcome, ExecRequest

if TYPE_CHECKING:
    import docker

log = logging.getLogger(__name__)

FALLBACK_UID = 1000
LABEL_PYTHON = "org.forest-slam-harness.python"
STDOUT_LOG = "stdout.log"
STDERR_LOG = "stderr.log"
#: Containers this process is running now (id -> the low-level API client that made it), so that a process told to
#: die (a sweep worker on SIGTERM) can remove them first: os._exit skips the ``finally`` that normally does.
_RUNNING: dict[str, Any] = {}


def remove_running_containers() -> int:
    """Force-remove every container this process is running now (best effort); returns how many were removed."""
    removed = 0
    for cid, api in list(_RUNNING.items()):
        try:
            api.remove_container(cid, force=True)
            removed += 1
        except Exception as exc:  # already gone, or the engine went away: nothing more to do
            log.debug("removing %s: %s", cid[:12], exc)
        _RUNNING.pop(cid, None)
    return removed


def _check_readable(path: Path, uid: int) -> None:
    """Raise :class:`RunnerError` when the container user ``uid`` cannot read the mounted ``path`` (only the mount
    point itself carries host permissions: the directories above it are created by the engine)."""
    st = os.stat(path)
    need = stat.S_IROTH | (stat.S_IXOTH if stat.S_ISDIR(st.st_mode) else 0)
    if st.st_uid != uid and (st.st_mode & need) != need:
        raise RunnerError(
            f"the container user (uid {uid}) cannot read this input (mode {stat.filemode(st.st_mode)}, "
            f"owner uid {st.st_uid})",
            file=path,
            field="ro_paths",
            hint="make it world-readable (chmod o+rX) or choose the container user with DockerBackend(user=...)",
        )


def _open_for_user(path: Path) -> None:
    """Make ``path`` and its sub-directories writable by any uid (used when the container user is not the owner)."""
    for root, dirs, _files in os.walk(path):
        for d in [root, *(os.path.join(root, x) for x in dirs)]:
            mode = os.stat(d).st_mode
            os.chmod(d, stat.S_IMODE(mode) | 0o777)


CONTAINER_WORKDIR = PurePosixPath("/harness/work")
CONTAINER_INPUTS = PurePosixPath("/harness/in")


class PathMap:
    """Host paths and where the container sees them: the work directory at :data:`CONTAINER_WORKDIR`, each
    read-only input at ``CONTAINER_INPUTS/<n>-<name>`` unless it lies inside the work directory (then it keeps its
    place below the work directory's mount). :meth:`rewrite` maps every host path prefix in a string (an argument
    ``key=/host/path/file`` or a bare path) to the container's, longest prefix first, at path boundaries only."""

    def __init__(self, workdir: Path, ro_paths: list[Path]):
        self.workdir = Path(workdir).resolve()
        self.targets: dict[Path, PurePosixPath] = {self.workdir: CONTAINER_WORKDIR}
        self.ro: list[tuple[Path, PurePosixPath]] = []
        for p in ro_paths:
            p = Path(p).resolve()
            if p in self.targets:
                continue
            if p.is_relative_to(self.workdir):
                target = CONTAINER_WORKDIR / p.relative_to(self.workdir).as_posix()
            else:
                target = CONTAINER_INPUTS / f"{len(self.ro)}-{p.name or 'root'}"
            self.targets[p] = target
            self.ro.append((p, target))
        prefixes = sorted(self.targets, key=lambda h: len(str(h)), reverse=True)
        self._rx = re.compile("|".join(f"({re.escape(str(h))})(?=/|$|[\\s,;:=])" for h in prefixes))
        self._by_group = [self.targets[h] for h in prefixes]

    def rewrite(self, text: str) -> str:
        def repl(m: re.Match[str]) -> str:
            return str(self._by_group[m.lastindex - 1]) if m.lastindex else m.group(0)

        return self._rx.sub(repl, text)


def container_argv(argv: list[str], labels: dict[str, str]) -> list[str]:
    """``argv`` for the container: identical to the host's, except that the host's own python interpreter (a
    runner's python child started with ``sys.executable``) becomes the image's interpreter, which the image names
    in its ``org.forest-slam-harness.python`` label."""
    import sys

    python = labels.get(LABEL_PYTHON)
    if not argv or not python:
        return list(argv)
    first = argv[0]
    host_pythons = {sys.executable, os.path.realpath(sys.executable)}
    if first in host_pythons or os.path.realpath(first) in host_pythons:
        return [python, *argv[1:]]
    return list(argv)


class _MemorySampler(threading.Thread):
    """Samples the container's resident memory (cgroup rss, MiB) from the stats stream until it stops, and keeps
    its CPU time (cgroup cpu usage, seconds) of the last sample: the stream samples about once a second, so the
    last second before the container exits can be missing."""

    def __init__(self, api: docker.APIClient, container_id: str):
        super().__init__(daemon=True, name=f"stats-{container_id[:12]}")
        self._api = api
        self._id = container_id
        self.peak_mb: float | None = None
        self.cpu_s: float | None = None

    def run(self) -> None:
        try:
            for sample in self._api.stats(self._id, stream=True, decode=True):
                mem = sample.get("memory_stats") or {}
                st = mem.get("stats") or {}
                rss = st.get("total_rss", st.get("rss"))  # cgroup v1
                if rss is None and "usage" in mem:  # cgroup v2: usage minus reclaimable file cache
                    rss = mem["usage"] - st.get("inactive_file", 0)
                cpu = ((sample.get("cpu_stats") or {}).get("cpu_usage") or {}).get("total_usage")
                if cpu:
                    self.cpu_s = max(self.cpu_s or 0.0, cpu / 1e9)
                if rss:
                    mb = rss / 2**20
                    self.peak_mb = mb if self.peak_mb is None else max(self.peak_mb, mb)
        except Exception as exc:  # the stream ends with the container; errors only lose the sample
            log.debug("stats stream of %s ended: %s", self._id[:12], exc)


class DockerBackend:
    """Executes requests in containers of ``req.image``.

    ``client`` a docker SDK client (default: :func:`harness.docker_engine.client`); ``pids_limit`` maximum tasks
    in the container; ``user`` forces ``uid:gid`` (default: the workdir owner, or 1000:1000 for a root-owned
    workdir); ``kill_grace_s`` how long the harness waits for a killed container to report its state."""

    name = "docker"

    def __init__(
        self,
        client: docker.DockerClient | None = None,
        pids_limit: int = 4096,
        user: str | None = None,
        init: bool = True,
        sample_memory: bool = True,
    ):
        self._client = client
        self.pids_limit = pids_limit
        self.user = user
        self.init = init
        self.sample_memory = sample_memory

    @property
    def client(self) -> docker.DockerClient:
        if self._client is None:
            from harness.docker_engine import client

            self._client = client()
        return self._client

    def _user_for(self, workdir: Path) -> str:
        if self.user:
            return self.user
        st = os.stat(workdir)
        if st.st_uid != 0:
            return f"{st.st_uid}:{st.st_gid}"
        _open_for_user(workdir)
        return f"{FALLBACK_UID}:{FALLBACK_UID}"

    @staticmethod
    def _mounts(paths: PathMap, uid: int | None = None) -> list:
        from docker.types import Mount

        mounts = [Mount(target=str(CONTAINER_WORKDIR), source=str(paths.workdir), type="bind", read_only=False)]
        for host, target in paths.ro:
            if not host.exists():
                raise RunnerError("input path to mount does not exist", file=host, field="ro_paths")
            if uid is not None:
                _check_readable(host, uid)
            mounts.append(Mount(target=str(target), source=str(host), type="bind", read_only=True))
        return mounts

    def execute(self, req: ExecRequest) -> ExecOutcome:
        from docker.errors import APIError

        workdir = Path(req.workdir).resolve()
        workdir.mkdir(parents=True, exist_ok=True)
        stdout_path, stderr_path = workdir / STDOUT_LOG, workdir / STDERR_LOG
        kwargs = self._container_kwargs(req, workdir)
        client = self.client
        container = None
        guard = DeathGuard()  # removes the container should this process be killed (SIGKILL skips the finally)
        try:
            try:
                container = client.containers.create(**kwargs)
            except APIError as exc:
                raise DockerError(f"cannot create a container of '{req.image}': {exc.explanation or exc}") from None
            _RUNNING[container.id] = client.api
            guard.watch_container(container.id)
            sampler = _MemorySampler(client.api, container.id) if self.sample_memory else None
            start = time.monotonic()
            container.start()
            if sampler is not None:
                sampler.start()
            timed_out = self._wait(container, req.timeout_s, start)
            wall = time.monotonic() - start
            container.reload()
            state = container.attrs["State"]
            code = int(state.get("ExitCode", -1))
            self._save_logs(container, stdout_path, stderr_path)
            if sampler is not None:
                sampler.join(timeout=2.0)
            sig = code - 128 if 128 < code <= 128 + 64 else None
            if state.get("Error"):
                log.warning("container of %s reported: %s", req.image, state["Error"])
            return ExecOutcome(
                exit_code=None if sig is not None else code,
                signal=sig,
                timed_out=timed_out,
                oom=bool(state.get("OOMKilled")) and not timed_out,
                wall_s=wall,
                peak_rss_mb=sampler.peak_mb if sampler is not None else None,
                stdout_path=stdout_path,
                stderr_path=stderr_path,
                cpu_s=sampler.cpu_s if sampler is not None else None,
            )
        finally:
            if container is not None:
                self._remove(container)
                _RUNNING.pop(container.id, None)
            guard.disarm()

    def _container_kwargs(self, req: ExecRequest, workdir: Path) -> dict[str, Any]:
        """The ``containers.create`` arguments of ``req``: its image (which must be present), argv and env with
        host paths rewritten to the mounts, the limits, no network, the caller's user."""
        from docker.errors import ImageNotFound

        if not req.image:
            raise RunnerError("the docker backend needs an image for this system", field="image")
        try:
            image = self.client.images.get(req.image)
        except ImageNotFound:
            raise DockerError(
                f"image '{req.image}' is not present in the engine",
                field="image",
                hint=f"build it with `harness build --system {req.image.split(':')[0].split('/')[-1]}`",
            ) from None
        mem = f"{int(req.memory_limit_mb)}m"
        env = {"HOME": "/tmp", **req.env}
        if req.cpus:
            env.setdefault("OMP_NUM_THREADS", str(max(1, int(req.cpus))))
        user = self._user_for(workdir)
        paths = PathMap(workdir, [Path(p) for p in req.ro_paths])
        kwargs: dict[str, Any] = dict(
            image=req.image,
            command=[paths.rewrite(a) for a in container_argv(req.argv, image.labels or {})],
            working_dir=str(CONTAINER_WORKDIR),
            environment={k: paths.rewrite(v) for k, v in env.items()},
            mounts=self._mounts(paths, int(user.split(":")[0]) if user.split(":")[0].isdigit() else None),
            user=user,
            network_mode="none",
            mem_limit=mem,
            memswap_limit=mem,
            pids_limit=self.pids_limit,
            init=self.init,
            detach=True,
            labels={"org.forest-slam-harness.run": str(workdir)},
        )
        if req.cpus:
            kwargs["nano_cpus"] = int(req.cpus * 1e9)
        return kwargs

    def _wait(self, container: docker.models.containers.Container, timeout_s: float, start: float) -> bool:
        """Block until the container exits; kill it when ``timeout_s`` has passed. Returns True if it was killed.

        Waits in slices so that Ctrl-C is seen promptly; the SDK's wait raises a requests timeout per slice."""
        import requests

        while True:
            remaining = timeout_s - (time.monotonic() - start)
            if remaining <= 0:
                log.info("container %s exceeded %.1f s: killing", container.short_id, timeout_s)
                try:
                    container.kill()
                except Exception as exc:  # it may have exited in between
                    log.debug("kill: %s", exc)
                container.wait(timeout=60)
                return True
            try:
                container.wait(timeout=max(1, min(5, int(remaining + 0.999))))
                return False
            except (requests.exceptions.ConnectionError, requests.exceptions.ReadTimeout):
                continue

    @staticmethod
    def _save_logs(container: docker.models.containers.Container, stdout_path: Path, stderr_path: Path) -> None:
        for path, out, err in ((stdout_path, True, False), (stderr_path, False, True)):
            with open(path, "wb") as fh:
                for chunk in container.logs(stdout=out, stderr=err, stream=True, follow=False):
                    fh.write(chunk)

    @staticmethod
    def _remove(container: docker.models.containers.Container) -> None:
        for attempt in range(3):
            try:
                container.remove(force=True)
                return
            except Exception as exc:
                from docker.errors import NotFound

                if isinstance(exc, NotFound):
                    return
                log.warning("removing container %s failed (%s), retrying", container.short_id, exc)
                time.sleep(0.5 * (attempt + 1))
