"""Fault matrix, one run: real signals sent to a real `harness run` of ORB-SLAM3 (local backend) and to harness
processes running small real systems. Whatever stops the harness, the system's process tree is gone within 2 s,
no unfinished run folder outlives it (or the next run, sweep or rebuild reclaims it) and the user reads one line."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest

from harness.run.api import RunSpec, execute_run
from harness.run.partial import stale_partials
from runners import registry
from tests._orphans import session_processes, session_token
from tests._run_fixtures import OracleRunner, write_tiny_sequence

REPO = Path(__file__).resolve().parents[1]
#: How long the system may outlive its harness (seconds).
GONE_WITHIN_S = 2.0


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_tiny_sequence(tmp_path_factory.mktemp("tiny") / "tiny", n=20, width=160, height=120)


def _default_sigint() -> None:
    """A child started from a test gets SIGINT as a terminal's foreground process does (not ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for(cmd_part: str, timeout_s: float = 60.0) -> int:
    """The pid of this session's process whose command line contains ``cmd_part``, once it runs."""
    token = session_token()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        found = [pid for pid, cmd in session_processes(token).items() if cmd_part in cmd]
        if found:
            return found[0]
        time.sleep(0.05)
    raise AssertionError(f"no process running {cmd_part} after {timeout_s} s")


def _gone_after(cmd_part: str, t0: float, timeout_s: float = 10.0) -> float:
    """Seconds from ``t0`` until no process of this session runs ``cmd_part``."""
    token = session_token()
    while time.monotonic() - t0 < timeout_s:
        if not any(cmd_part in cmd for cmd in session_processes(token).values()):
            return time.monotonic() - t0
        time.sleep(0.02)
    return float("inf")


def _lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=lambda s: s.name)
def test_signal_to_harness_run_stops_orbslam3(seq_dir: Path, vocab: Path, tmp_path: Path, sig: signal.Signals) -> None:
    """SIGINT (Ctrl-C), SIGTERM (`timeout`, schedulers) or SIGKILL to `harness run` while ORB-SLAM3 tracks: the
    orbslam3_child process is gone within 2 s; SIGINT/SIGTERM remove the run folder and print one line; the
    `.partial` folder a SIGKILL leaves is reclaimed (and counted) by `harness results --rebuild`."""
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "harness", "run", "-s", "orbslam3", "-d", str(seq_dir), "--no-appearance",
           "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)  # fmt: skip
    try:
        _wait_for("runners.orbslam3_child")
        time.sleep(1.0)  # tracking, writing driver_frames.csv
        t0 = time.monotonic()
        proc.send_signal(sig)
        assert _gone_after("runners.orbslam3_child", t0) < GONE_WITHIN_S
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    partials = list(out.glob("orbslam3/*/.*.partial"))
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL and len(partials) == 1
        rebuilt = subprocess.run([sys.executable, "-m", "harness", "results", "--rebuild", "--out", str(out)],
                                 cwd=REPO, capture_output=True, text=True, timeout=60)  # fmt: skip
        assert rebuilt.returncode == 0, rebuilt.stderr
        assert "1 unfinished run folder(s) of killed runs removed" in rebuilt.stdout
        assert not partials[0].exists()
        return
    assert proc.returncode == 128 + sig
    (line,) = _lines(stderr)
    assert line.startswith(f"interrupted by {sig.name}:") and "Traceback" not in stderr
    assert partials == [] and list(out.glob("orbslam3/*/*")) == []  # nothing half-written


GRANDCHILD = "-c import time; time.sleep(600)  # grandchild"  # in the command lines of the system's processes only
CHILD = "-c import subprocess, sys, time"

# A system whose first process starts a grandchild (in the same process group) and both wait: only the guard
# process can end the grandchild when the harness is SIGKILLed (the parent-death signal reaches the child only).
FAMILY = "import subprocess, sys, time\nsubprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)  # grandchild'])\ntime.sleep(600)\n"

DRIVER = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    from harness.run.api import RunSpec, execute_run
    from runners import registry
    from tests._run_fixtures import OracleRunner
    FamilyRunner = type("Runner_family", (OracleRunner,), {"name": "test_family", "code": sys.argv[3]})
    registry.SYSTEMS["test_family"] = FamilyRunner
    execute_run(RunSpec(system="test_family", dataset=sys.argv[1], out_root=Path(sys.argv[2]), appearance=False,
                        timeout_s=600))
    """
)


def test_sigkill_of_the_harness_kills_the_whole_system_tree(tiny: Path, tmp_path: Path,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """SIGKILL of a harness whose system has a grandchild: child (parent-death signal) and grandchild (guard
    process) are gone within 2 s, and the next run into the same output root reclaims the `.partial` folder."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, str(tiny), str(out), FAMILY], cwd=REPO)
    try:
        _wait_for(GRANDCHILD)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        assert _gone_after(GRANDCHILD, t0) < GONE_WITHIN_S
        assert _gone_after(CHILD, t0) < GONE_WITHIN_S
        assert _gone_after("harness.run.backends.guard", t0) < GONE_WITHIN_S
    finally:
        proc.kill()
        proc.wait()
    (partial,) = out.glob("test_family/*/.*.partial")
    time.sleep(1.0)  # older than a folder a live run may not have locked yet
    assert stale_partials(out) == [partial]
    monkeypatch.setitem(registry.SYSTEMS, OracleRunner.name, OracleRunner)
    rec = execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=out, appearance=False))
    assert rec.status == "ok" and not partial.exists()


def test_a_live_run_folder_is_never_reclaimed(tiny: Path, tmp_path: Path) -> None:
    """The `.partial` folder of a run in progress (its harness alive) is left alone by another process's
    reclaim, however old it is."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, str(tiny), str(out), FAMILY], cwd=REPO)
    try:
        _wait_for(GRANDCHILD)
        time.sleep(1.2)
        (partial,) = out.glob("test_family/*/.*.partial")
        from harness.run.partial import reclaim_partials

        assert reclaim_partials(out) == [] and partial.is_dir()
        proc.send_signal(signal.SIGTERM)  # no CLI handler here: SIGTERM kills it like SIGKILL would
        proc.wait(timeout=10)
        assert _gone_after(GRANDCHILD, time.monotonic()) < GONE_WITHIN_S
    finally:
        proc.kill()
        proc.wait()


DOCKER_DRIVER = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    from harness.run.backends.docker import DockerBackend
    from harness.run.contract import ExecRequest
    DockerBackend().execute(ExecRequest(argv=["sleep", "600"], workdir=Path(sys.argv[1]), image=sys.argv[2],
                                        timeout_s=600, memory_limit_mb=256))
    """
)


def _containers(client: Any, workdir: Path) -> list[dict[str, Any]]:
    """The containers of the run in ``workdir`` (one listing call: a container removed meanwhile is not an error)."""
    label = f"org.forest-slam-harness.run={workdir.resolve()}"
    return client.api.containers(all=True, filters={"label": label})


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=lambda s: s.name)
def test_harness_death_removes_its_container(docker_engine: Any, tmp_path: Path, sig: signal.Signals) -> None:
    """A harness process killed (SIGKILL: no `finally` runs; SIGTERM without a handler: the same) while its
    system runs in a container: the guard process removes the container within 2 s (it belongs to the engine,
    so no parent-death signal reaches it)."""
    from tests._docker_fixtures import BASE_IMAGE

    workdir = tmp_path / "work"
    proc = subprocess.Popen([sys.executable, "-c", DOCKER_DRIVER, str(workdir), BASE_IMAGE], cwd=REPO)
    try:
        deadline = time.monotonic() + 60
        while not [c for c in _containers(docker_engine, workdir) if c["State"] == "running"]:
            assert time.monotonic() < deadline and proc.poll() is None, "the container did not start"
            time.sleep(0.1)
        t0 = time.monotonic()
        proc.send_signal(sig)
        while _containers(docker_engine, workdir) and time.monotonic() - t0 < 10:
            time.sleep(0.05)
        assert not _containers(docker_engine, workdir) and time.monotonic() - t0 < GONE_WITHIN_S
    finally:
        proc.kill()
        proc.wait()
        for c in _containers(docker_engine, workdir):
            docker_engine.api.remove_container(c["Id"], force=True)
