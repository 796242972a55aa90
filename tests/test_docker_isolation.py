"""The docker backend's isolation and limits, on real containers of the locally made debian:bookworm image."""

from __future__ import annotations

import _thread
import os
import signal
import threading
import time
from pathlib import Path

import pytest

from harness.docker_engine import BASE_IMAGE
from harness.errors import DockerError, RunnerError
from harness.run.backends.docker import DockerBackend
from harness.run.contract import ExecRequest

pytestmark = [pytest.mark.docker, pytest.mark.slow]
RUN_LABEL = "org.forest-slam-harness.run"


def _leftovers(client, workdir: Path) -> list:
    return client.containers.list(all=True, filters={"label": f"{RUN_LABEL}={workdir.resolve()}"})


@pytest.fixture()
def dirs(tmp_path: Path) -> tuple[Path, Path]:
    data = tmp_path / "dataset"
    data.mkdir()
    (data / "times.txt").write_text("0.0\n")
    work = tmp_path / "work"
    work.mkdir()
    return data, work


def _req(argv: list[str], work: Path, data: Path, **kw) -> ExecRequest:
    return ExecRequest(argv=argv, workdir=work, ro_paths=[data], image=BASE_IMAGE, **{"timeout_s": 60.0, **kw})


def test_backends_by_name() -> None:
    from harness.run.backends import get_backend
    from harness.run.backends.local import LocalBackend

    assert isinstance(get_backend("local"), LocalBackend) and get_backend("local").name == "local"
    assert DockerBackend.name == "docker"
    with pytest.raises(RunnerError, match="backend"):
        get_backend("k8s")


def test_mounts_user_logs_and_no_network(docker_engine, dirs) -> None:
    data, work = dirs
    script = (
        f"id -u; cat {data}/times.txt; pwd; echo to-stderr >&2; echo result > out.txt; "
        f"if touch {data}/written 2>/dev/null; then echo DATASET-WRITABLE; else echo dataset-read-only; fi; "
        "if (echo > /dev/tcp/1.1.1.1/80) 2>/dev/null; then echo NETWORK; else echo no-network; fi; "
        "if getent hosts deb.debian.org >/dev/null; then echo DNS; else echo no-dns; fi; "
        "ls /sys/class/net"
    )
    out = DockerBackend(client=docker_engine).execute(_req(["bash", "-c", script], work, data))
    assert out.exit_code == 0 and out.signal is None and not out.timed_out and not out.oom
    stdout = out.stdout_path.read_text().split()
    assert out.stdout_path == work / "stdout.log" and out.stderr_path == work / "stderr.log"
    assert stdout[0] == "1000"  # the workdir is root-owned here: the fixed non-root uid
    assert stdout[1] == "0.0" and stdout[2] == "/harness/work"  # neutral mount points, host paths rewritten
    assert "dataset-read-only" in stdout and "DATASET-WRITABLE" not in stdout
    assert "no-network" in stdout and "no-dns" in stdout
    assert stdout[-1] == "lo"  # only the loopback interface exists
    assert out.stderr_path.read_text().strip() == "to-stderr"
    assert (work / "out.txt").read_text() == "result\n"
    assert not (data / "written").exists()
    assert _leftovers(docker_engine, work) == []


def test_inputs_under_a_private_home_directory(docker_engine, tmp_path: Path) -> None:
    """A data root below a 0700 directory (root's home, as the default cache is when run as root) is readable:
    the container sees the inputs at neutral mount points, and every host path in argv is rewritten to them."""
    home = tmp_path / "home"
    data = home / ".cache" / "harness" / "datasets" / "seq"
    data.mkdir(parents=True)
    (data / "times.txt").write_text("0.5\n")
    vocab = home / ".cache" / "harness" / "vocab" / "voc.txt"
    vocab.parent.mkdir(parents=True)
    vocab.write_text("10 5 0 0")
    home.chmod(0o700)
    work = tmp_path / "work"
    work.mkdir()
    script = f"cat {data}/times.txt; cat {vocab}; echo; echo $MYPATH; ls {data}"
    req = ExecRequest(argv=["sh", "-c", script], workdir=work, ro_paths=[data, vocab], image=BASE_IMAGE,
                      env={"MYPATH": f"{data}/times.txt"}, timeout_s=60.0)  # fmt: skip
    out = DockerBackend(client=docker_engine).execute(req)
    assert out.exit_code == 0, out.stderr_path.read_text()
    lines = out.stdout_path.read_text().split()
    assert lines[:2] == ["0.5", "10"] and lines[4] == "0", lines
    assert lines[5].startswith("/harness/in/") and lines[5].endswith("/times.txt")
    assert lines[-1] == "times.txt"


def test_workdir_owner_uid_is_used(docker_engine, dirs) -> None:
    data, work = dirs
    os.chown(work, 4321, 4321)
    out = DockerBackend(client=docker_engine).execute(_req(["sh", "-c", "id -u; id -g; touch mine"], work, data))
    assert out.exit_code == 0
    assert out.stdout_path.read_text().split() == ["4321", "4321"]
    assert (work / "mine").stat().st_uid == 4321


def test_exit_code_and_signal(docker_engine, dirs) -> None:
    data, work = dirs
    backend = DockerBackend(client=docker_engine)
    assert backend.execute(_req(["sh", "-c", "exit 3"], work, data)).exit_code == 3
    out = backend.execute(_req(["sh", "-c", "kill -SEGV $$"], work, data))
    assert out.exit_code is None and out.signal == 11 and not out.oom and not out.timed_out


def test_memory_limit_is_recorded_as_oom_and_removed(docker_engine, dirs) -> None:
    data, work = dirs
    # tail keeps a line without newline in memory: /dev/zero grows it until the cgroup limit
    out = DockerBackend(client=docker_engine).execute(_req(["tail", "/dev/zero"], work, data, memory_limit_mb=48))
    assert out.oom and not out.timed_out and out.signal == 9
    assert _leftovers(docker_engine, work) == []


def test_timeout_kills_and_removes(docker_engine, dirs) -> None:
    data, work = dirs
    t0 = time.monotonic()
    out = DockerBackend(client=docker_engine).execute(
        _req(["sh", "-c", "echo started; sleep 300"], work, data, timeout_s=2.0)
    )
    assert out.timed_out and not out.oom
    assert 2.0 <= out.wall_s < 20 and time.monotonic() - t0 < 60
    assert out.stdout_path.read_text() == "started\n"  # logs up to the kill are kept
    assert _leftovers(docker_engine, work) == []


def test_ctrl_c_removes_the_container(docker_engine, dirs) -> None:
    data, work = dirs
    started = threading.Event()

    def interrupt() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if _leftovers(docker_engine, work):
                started.set()
                time.sleep(1.0)
                _thread.interrupt_main()
                return
            time.sleep(0.2)

    # Ctrl-C must raise KeyboardInterrupt here whatever an earlier test (or library) did with SIGINT
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        threading.Thread(target=interrupt, daemon=True).start()
        with pytest.raises(KeyboardInterrupt):
            DockerBackend(client=docker_engine).execute(_req(["sleep", "300"], work, data, timeout_s=120))
    finally:
        signal.signal(signal.SIGINT, previous)
    assert started.is_set()
    assert _leftovers(docker_engine, work) == []


_WORKER = """
import os, sys
from pathlib import Path
from harness.run.backends.docker import DockerBackend
from harness.docker_engine import BASE_IMAGE
from harness.experiments.sweep.executors import _pool_worker_init
from harness.run.contract import ExecRequest

_pool_worker_init(os.getppid())
DockerBackend().execute(ExecRequest(argv=["sleep", "300"], workdir=Path(sys.argv[1]), ro_paths=[Path(sys.argv[2])],
                                    image=BASE_IMAGE, timeout_s=120.0))
"""


def test_a_terminated_sweep_worker_removes_its_container(docker_engine, dirs) -> None:
    """SIGTERM to a sweep's pool worker (what an interrupted sweep sends) exits it at once: the container it was
    running must go too, although it belongs to the engine and not to the worker's process tree."""
    import subprocess
    import sys

    data, work = dirs
    proc = subprocess.Popen([sys.executable, "-c", _WORKER, str(work), str(data)], env=dict(os.environ))
    try:
        deadline = time.monotonic() + 60
        while not _leftovers(docker_engine, work) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        assert _leftovers(docker_engine, work), "the container never started"
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 128 + signal.SIGTERM
        assert _leftovers(docker_engine, work) == []
    finally:
        if proc.poll() is None:
            proc.kill()
        for container in _leftovers(docker_engine, work):
            container.remove(force=True)


def test_missing_image_and_missing_input(docker_engine, dirs, tmp_path: Path) -> None:
    data, work = dirs
    backend = DockerBackend(client=docker_engine)
    with pytest.raises(DockerError, match="harness build --system nosuch"):
        backend.execute(ExecRequest(argv=["true"], workdir=work, image="forest-slam/nosuch:0"))
    with pytest.raises(RunnerError, match="does not exist"):
        backend.execute(_req(["true"], work, tmp_path / "absent"))
    private = tmp_path / "private"
    private.mkdir(mode=0o700)
    with pytest.raises(RunnerError, match="cannot read this input"):
        backend.execute(_req(["true"], work, private))
