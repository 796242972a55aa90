"""Finding the engine, clear errors when there is none, and the idempotent engine script."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from harness import docker_engine as de
from harness.errors import DockerError


def test_unreachable_engine_is_a_clear_docker_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("DOCKER_HOST", f"unix://{tmp_path}/absent.sock")
    with pytest.raises(DockerError) as err:
        de.connect()
    text = str(err.value)
    assert f"unix://{tmp_path}/absent.sock" in text and "does not answer" in text
    assert ".ci/docker-engine.sh" in text
    assert de.engine_available() is not None


def test_no_engine_anywhere(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("DOCKER_HOST", raising=False)
    monkeypatch.setenv("HARNESS_DOCKER_DIR", str(tmp_path))
    monkeypatch.setattr(de, "SYSTEM_SOCKET", tmp_path / "no-system.sock")
    assert de.docker_host() is None
    with pytest.raises(DockerError, match="no Docker engine found"):
        de.connect()


def test_private_socket_is_found(monkeypatch: pytest.MonkeyPatch, docker_engine) -> None:
    url = de.docker_host()
    assert url is not None
    sock = Path(url.removeprefix("unix://"))
    monkeypatch.delenv("DOCKER_HOST", raising=False)
    monkeypatch.setenv("HARNESS_DOCKER_DIR", str(sock.parent))
    assert de.docker_host() == f"unix://{sock}"


@pytest.mark.docker
def test_engine_script_is_idempotent_and_base_image_is_bookworm(docker_engine) -> None:
    if de.docker_host() != f"unix://{de.private_socket()}":
        pytest.skip("the session uses an engine other than the private one")
    proc = subprocess.run(["bash", str(de.ENGINE_SCRIPT)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == f"DOCKER_HOST=unix://{de.private_socket()}"
    assert "engine already answering" in proc.stderr and f"base image {de.BASE_IMAGE} present" in proc.stderr
    out = docker_engine.containers.run(de.BASE_IMAGE, ["cat", "/etc/os-release"], remove=True, network_mode="none")
    assert b"VERSION_CODENAME=bookworm" in out
