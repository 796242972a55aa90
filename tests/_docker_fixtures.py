"""Docker fixtures: a running engine (the private one from .ci/docker-engine.sh) and images built once per session.

tests/conftest.py makes them available to every test.
``classic_image`` gives the image of a classic system (ORB-SLAM2, DSO, LSD-SLAM, SVO): the one present in the
engine (``.ci/run`` builds all four from the pinned archives first), else built here from those archives.
The engine fixture reuses an engine that already answers (``$DOCKER_HOST`` or the private socket); otherwise it runs
``.ci/docker-engine.sh``, which installs docker.io/debootstrap when missing, starts a private dockerd and creates the
``debian:bookworm`` base image. It skips (with the script's reason) only when no engine can be started here; with
``HARNESS_REQUIRE_DOCKER=1`` (CI) that is a failure instead.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import pytest

from harness.docker_engine import BASE_IMAGE


def _unavailable(reason: str) -> None:
    if os.environ.get("HARNESS_REQUIRE_DOCKER") == "1":
        pytest.fail(f"Docker engine required (HARNESS_REQUIRE_DOCKER=1) but unavailable: {reason}")
    pytest.skip(f"no Docker engine can be started here: {reason}")


@pytest.fixture(scope="session")
def docker_engine():
    """A pinged docker SDK client for an engine that has the base image."""
    from harness import docker_engine as de
    from harness.errors import DockerError

    reason = de.engine_available()
    if reason is None and de.image_present(BASE_IMAGE):
        return de.client()
    try:
        de.start_private_engine()
    except DockerError as exc:
        _unavailable(str(exc))
    reason = de.engine_available()
    if reason is not None:
        _unavailable(reason)
    return de.client()


@pytest.fixture(scope="session")
def built_image(docker_engine) -> Callable[[str], str]:
    """``built_image(system) -> tag``: builds docker/<system> once per session (layer cache makes rebuilds of an
    unchanged context take seconds) and returns the tag the system's runner uses."""
    from harness.images.build import build_image

    done: dict[str, str] = {}

    def _build(system: str) -> str:
        if system not in done:
            done[system] = build_image(system).tag
        return done[system]

    return _build


@pytest.fixture(scope="session")
def classic_image(docker_engine) -> Callable[[str], str]:
    """``classic_image(system) -> tag`` for orbslam2/dso/lsd_slam/svo: present, or built from the pinned upstream
    archive beside the clone (offline); a failure (CI) or skip with the reason when neither is possible."""
    from harness import docker_engine as de
    from harness.images.build import build_image, default_tag
    from tests.conftest import SHARED_UPSTREAM

    def _image(system: str) -> str:
        tag = default_tag(system)
        if de.image_present(tag):
            return tag
        archive = SHARED_UPSTREAM / f"{system}.tar.gz"
        if not archive.is_file():
            reason = f"image {tag} is not built and its pinned sources ({archive}) are not beside the clone"
            if os.environ.get("HARNESS_REQUIRE_DOCKER") == "1":
                pytest.fail(f"classic image required (HARNESS_REQUIRE_DOCKER=1): {reason}")
            pytest.skip(reason)
        return build_image(system, source=archive).tag

    return _image
