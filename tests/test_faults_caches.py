"""Fault matrix, caches: a real process SIGKILLed while it writes a synthetic dataset, a prepared dataset or the
default vocabulary leaves a temporary beside the entry; the next use removes it, and never the temporary of a
writer that is still alive."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from harness.catalog.prepare import prepare_dataset
from harness.synth import make_params
from harness.synth.embedded import ensure_generated
from harness.vocab import check_vocabulary, default_vocabulary, default_vocabulary_path
from tests._datasets_fixtures import write_euroc

REPO = Path(__file__).resolve().parents[1]
#: Seconds the writer in a child process sleeps at each progress event, so that it is caught mid-write.
SLOW_S = 0.4

PREAMBLE = textwrap.dedent(
    f"""
    import sys, time
    from pathlib import Path
    def slow(event):
        time.sleep({SLOW_S})
    """
)
SYNTH = PREAMBLE + textwrap.dedent(
    """
    from harness.synth import make_params
    from harness.synth.embedded import ensure_generated
    params = make_params("forest", frames=int(sys.argv[2]), fps=10.0, camera={"width": 160, "height": 120},
                         motion={"length_m": 1.0})
    ensure_generated(params, Path(sys.argv[1]), progress=slow, workers=1)
    """
)
PREPARE = PREAMBLE + textwrap.dedent(
    """
    from harness.catalog.prepare import prepare_dataset
    prepare_dataset("euroc", sys.argv[1], slow, root=Path(sys.argv[2]), sequence=sys.argv[3])
    """
)
VOCAB = PREAMBLE + textwrap.dedent(
    """
    from harness.vocab import default_vocabulary
    default_vocabulary(progress=lambda e: slow(e) if e.task == "vocabulary: writing" else None, images=[sys.argv[1]])
    """
)


def _params(frames: int):  # the parameters SYNTH renders
    return make_params("forest", frames=frames, fps=10.0, camera={"width": 160, "height": 120},
                       motion={"length_m": 1.0})  # fmt: skip


@contextmanager
def _writer(script: str, *args: str, temporaries: str, where: Path, env: dict[str, str] | None = None
            ) -> Iterator[tuple[subprocess.Popen, Path]]:
    """A child process running ``script``, once the temporary it writes (``where.glob(temporaries)``) exists;
    killed on leaving."""
    proc = subprocess.Popen([sys.executable, "-c", script, *args], cwd=REPO, env={**os.environ, **(env or {})},
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while not (found := list(where.glob(temporaries))):
            if proc.poll() is not None:
                raise AssertionError(f"the writer ended before writing its temporary: {proc.stderr.read()}")
            assert time.monotonic() < deadline, "the writer never wrote its temporary"
            time.sleep(0.01)
        (tmp,) = found
        yield proc, tmp
    finally:
        proc.kill()
        proc.wait()
        if proc.stderr:
            proc.stderr.close()


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(timeout=10) == -signal.SIGKILL


@pytest.fixture(scope="module")
def frames(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small textured sequence to train vocabularies on."""
    return ensure_generated(_params(12), tmp_path_factory.mktemp("frames") / "forest", workers=1)


def test_killed_synthetic_generation_is_reclaimed_by_the_next(tmp_path: Path) -> None:
    out = tmp_path / "data" / "synthetic_a"
    with _writer(SYNTH, str(out), "30", temporaries=".synthetic_a.tmp*", where=out.parent) as (proc, tmp):
        _kill(proc)
    assert tmp.is_dir() and not out.exists()
    ensure_generated(_params(4), out, workers=1)
    assert not tmp.exists() and (out / "times.txt").is_file()
    assert sorted(p.name for p in out.parent.iterdir()) == [".synthetic_a.lock", "synthetic_a"]


def test_live_synthetic_generation_is_left_alone(tmp_path: Path) -> None:
    data = tmp_path / "data"
    with _writer(SYNTH, str(data / "a"), "30", temporaries=".a.tmp*", where=data) as (proc, tmp):
        ensure_generated(_params(4), data / "b", workers=1)  # reclaims the temporaries of dead writers beside it
        assert tmp.is_dir() and proc.poll() is None
        (data / ".c.tmp-dead").mkdir()  # a dead writer's, for contrast
        (data / ".c.lock").touch()
        ensure_generated(_params(5), data / "b", workers=1)
        assert tmp.is_dir() and not (data / ".c.tmp-dead").exists()


def test_killed_prepare_is_reclaimed_by_the_next(tmp_path: Path) -> None:
    src = write_euroc(tmp_path / "dl" / "V1_01_easy", n=8)
    root = tmp_path / "data"
    with _writer(PREPARE, str(src), str(root), "a", temporaries="euroc/.a.tmp*", where=root) as (proc, tmp):
        _kill(proc)
    assert tmp.is_dir()
    out = prepare_dataset("euroc", src, root=root, sequence="a")
    assert out == root / "euroc" / "a" and (out / "times.txt").is_file() and not tmp.exists()
    assert sorted(p.name for p in out.parent.iterdir()) == [".a.lock", "a"]


def test_live_prepare_is_left_alone(tmp_path: Path) -> None:
    src = write_euroc(tmp_path / "dl" / "V1_01_easy", n=8)
    root = tmp_path / "data"
    with _writer(PREPARE, str(src), str(root), "a", temporaries="euroc/.a.tmp*", where=root) as (proc, tmp):
        prepare_dataset("euroc", src, root=root, sequence="b")
        assert tmp.is_dir() and proc.poll() is None


def test_killed_vocabulary_build_is_reclaimed_by_the_next(frames: Path, tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    cache = tmp_path / "cache"
    monkeypatch.setenv("HARNESS_CACHE", str(cache))
    path = default_vocabulary_path()
    with _writer(VOCAB, str(frames), temporaries=f".{path.name}.tmp*", where=path.parent,
                 env={"HARNESS_CACHE": str(cache)}) as (proc, tmp):
        _kill(proc)
    assert tmp.is_file() and not path.exists()
    assert default_vocabulary(images=[frames]) == path and not tmp.exists()
    assert sorted(p.name for p in path.parent.iterdir()) == [f".{path.name}.checksum", f".{path.name}.lock",
                                                             path.name]


def test_live_vocabulary_build_is_waited_for(frames: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A second first use while a live process writes the vocabulary waits for it and gets its file (its
    temporary was not taken away: the writer's rename succeeded)."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("HARNESS_CACHE", str(cache))
    path = default_vocabulary_path()
    with _writer(VOCAB, str(frames), temporaries=f".{path.name}.tmp*", where=path.parent,
                 env={"HARNESS_CACHE": str(cache)}) as (proc, tmp):
        got: list[Path] = []
        second = threading.Thread(target=lambda: got.append(default_vocabulary(images=[frames])))
        second.start()
        assert proc.wait(timeout=120) == 0, proc.stderr.read() if proc.stderr else ""
        second.join(timeout=60)
    assert got == [path] and not tmp.exists() and check_vocabulary(path)[1] == 5
