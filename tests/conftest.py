"""Shared fixtures: the real data beside the clone, and an isolated harness cache per test session."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests._browser import screenshots  # noqa: F401 - fixture: a test's browser screenshot folder
from tests._docker_fixtures import built_image, classic_image, docker_engine  # noqa: F401 - fixtures for every test
from tests._nightly_fixtures import three_nights  # noqa: F401 - three real nights, shared by the nightly tests
from tests._orphans import left_running, session_processes, session_token

if os.environ.get("PYTEST_XDIST_WORKER"):
    # pytest-xdist starts its workers with COLUMNS=80 and LINES=24, which the CLI's tables read as a terminal's
    # width; a worker runs the tests in the environment a single pytest process has
    for _name in ("COLUMNS", "LINES"):
        os.environ.pop(_name, None)

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
SHARED_UPSTREAM = SHARED / "upstream"  # the pinned upstream sources of the classic images, one archive each


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The real-data folder beside the clone (``SHARED``: real EuRoC frames and trajectories); skip when a user's
    clone lacks it."""
    if not (SHARED / "data").is_dir():
        pytest.skip(f"real data not present: {SHARED / 'data'} is absent (only shipped beside the project's CI)")
    return SHARED


def _session_cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh cache directory for this session; under pytest-xdist one directory shared by every worker (the
    harness's caches lock what they build, so a dataset or vocabulary one worker builds the other reuses)."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = tmp_path_factory.getbasetemp().parent / "harness-cache"
        shared.mkdir(exist_ok=True)
        return shared
    return tmp_path_factory.mktemp("harness-cache")


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Under ``--dist loadgroup`` a test file runs on one worker, so its module fixtures are built once; files
    that share a costly session fixture name one group (``pytestmark = pytest.mark.xdist_group("NAME")``); the
    groups of slow tests come first."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))

    def group(item: pytest.Item) -> str:
        return str(item.get_closest_marker("xdist_group").args[0])  # type: ignore[union-attr]

    slow = {group(item) for item in items if item.get_closest_marker("slow") or item.get_closest_marker("docker")}
    items.sort(key=lambda item: group(item) not in slow)


def _printable(text: str) -> str:
    """``text`` with every lone surrogate (a non-UTF-8 byte of a file name, as Python decodes it) escaped."""
    return text.encode("utf-8", "backslashreplace").decode("utf-8")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]):  # type: ignore[no-untyped-def]
    """A test's report as UTF-8: the tests of non-UTF-8 file names capture such names in their output, which a
    pytest-xdist worker cannot send to the controller as they are."""
    outcome = yield
    report = outcome.get_result()
    report.sections = [(key, _printable(value)) for key, value in report.sections]
    if report.longrepr is not None and not isinstance(report.longrepr, tuple):
        text = str(report.longrepr)
        if _printable(text) != text:
            report.longrepr = _printable(text)


@pytest.fixture(scope="session", autouse=True)
def harness_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Point HARNESS_CACHE (and so the data root) at one directory for the whole session.

    Generated datasets and vocabularies are built once per session; set HARNESS_TEST_CACHE to keep them across
    sessions while developing.
    """
    root = Path(os.environ.get("HARNESS_TEST_CACHE") or _session_cache_dir(tmp_path_factory))
    os.environ["HARNESS_CACHE"] = str(root)
    os.environ.pop("HARNESS_DATA", None)
    return root


@pytest.fixture(autouse=True)
def no_orphan_processes() -> Iterator[None]:
    """Fail a test that leaves a process it started running (a system, a pool worker, a guard), even one
    re-parented to init; what is left is killed so that the next test starts clean."""
    token = session_token()
    before = set(session_processes(token))
    yield
    extra = left_running(token, before)
    for pid in extra:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    assert not extra, f"processes left running by this test: {extra}"


@pytest.fixture(scope="session")
def seq_dir(harness_cache: Path) -> Path:
    """The short clean synthetic trail the ORB-SLAM3 run tests track (tests/_run_seq.py), rendered once."""
    from tests._run_seq import clean_sequence

    return clean_sequence(harness_cache)


@pytest.fixture(scope="session")
def vocab(seq_dir: Path) -> Path:
    """The default vocabulary, trained here on the clean frames when the session has not built it yet."""
    from harness.vocab import default_vocabulary

    return default_vocabulary(images=[seq_dir])
