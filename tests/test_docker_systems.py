"""orbslam3 and colmap in their images vs the local backend, on a short synthetic sequence.

Runs the runner's own prepare/collect with the docker backend (the same steps `harness run --backend docker`
takes) and with the local backend, and compares status, frame counts and tracked fraction. The images are built
once per session (docker layer cache: seconds when the context is unchanged, ~3 and ~6 minutes from scratch).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from harness.run.backends.docker import DockerBackend
from harness.run.backends.local import LocalBackend
from harness.run.contract import ExecOutcome, RunStatus, SystemOutput
from harness.run.status import classify
from harness.run.systems import get_runner

pytestmark = [pytest.mark.docker, pytest.mark.slow]


@pytest.fixture(scope="session")
def short_sequence(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from harness.synth.generate import generate
    from harness.synth.presets import make_params

    out = tmp_path_factory.mktemp("docker-seq") / "trail40"  # 320x240: what is compared is the backend, not the image
    generate(make_params("trail", frames=40, seed=3, camera={"width": 320, "height": 240}), out, workers=1)
    return out


@pytest.fixture(scope="session")
def small_vocab(tmp_path_factory: pytest.TempPathFactory, short_sequence: Path) -> Path:
    from harness.vocab.build import build_vocabulary

    out = tmp_path_factory.mktemp("docker-vocab") / "voc-k10-L5.txt"
    build_vocabulary([short_sequence], k=10, levels=5, out=out, max_images=40)
    return out


def _run(system: str, params: dict, seq_dir: Path, workdir: Path, backend, image: str | None, n_frames: int):
    from harness.datasets.canonical import read_canonical

    runner = get_runner(system)
    seq = read_canonical(seq_dir)
    if n_frames < len(seq):
        seq = seq.head(n_frames)  # materialised into the workdir (read-write mount)
    workdir.mkdir(parents=True)
    req = runner.prepare(seq, runner.parse_params(params), workdir)
    req.image, req.timeout_s, req.memory_limit_mb = image, 600.0, 4096
    outcome: ExecOutcome = backend.execute(req)
    return req, outcome, runner.collect(workdir, outcome)


def _tracked_fraction(out: SystemOutput) -> float:
    return out.n_tracked / max(1, len(out.frames))


@pytest.mark.parametrize(
    "system,params_fn,n_frames,noise",
    [
        ("orbslam3", lambda voc: {"n_features": 1500, "vocab": voc}, 40, 0.25),
        # COLMAP is slow on 2 cores: 16 frames, small images, few features
        ("colmap", lambda voc: {"max_features": 512, "max_image_size": 240, "overlap": 3}, 16, 0.25),
    ],
)
def test_image_matches_local_backend(
    system, params_fn, n_frames, noise, built_image, short_sequence, small_vocab, tmp_path: Path, docker_engine
) -> None:
    runner = get_runner(system)
    if runner.unavailable_reason("local"):
        pytest.skip(f"local {system} unavailable for the comparison: {runner.unavailable_reason('local')}")
    image = built_image(system)
    labels = docker_engine.images.get(image).labels
    assert labels["org.forest-slam-harness.system"] == system
    params = params_fn(small_vocab)

    req, outcome, docker_out = _run(system, params, short_sequence, tmp_path / "docker", DockerBackend(), image, n_frames)
    assert not outcome.timed_out and not outcome.oom, outcome.stderr_path.read_text()[-2000:]
    assert outcome.exit_code == 0, outcome.stderr_path.read_text()[-2000:]
    assert outcome.stdout_path.stat().st_size > 0  # the system's own log was captured
    _, local_outcome, local_out = _run(system, params, short_sequence, tmp_path / "local", LocalBackend(), None, n_frames)
    assert local_outcome.exit_code == 0

    # the same frames were reported, with the same status, and a tracked fraction within run-to-run noise
    assert [f.index for f in docker_out.frames] == [f.index for f in local_out.frames]
    assert len(docker_out.frames) == n_frames
    status_docker, _ = classify(outcome, None, docker_out.n_tracked, n_frames, lost_below=0.5)
    status_local, _ = classify(local_outcome, None, local_out.n_tracked, n_frames, lost_below=0.5)
    # ORB-SLAM3 barely initialises on 40 synthetic trail frames (a few tracked frames, varying from run to run):
    # "never tracked" and "lost" are then the same outcome within run-to-run noise
    weak = {RunStatus.not_initialised, RunStatus.lost}
    assert status_docker == status_local or {status_docker, status_local} <= weak, (status_docker, status_local)
    assert abs(_tracked_fraction(docker_out) - _tracked_fraction(local_out)) <= noise
    if system == "colmap":  # deterministic enough for a strong check: both register (nearly) every frame
        assert status_docker == status_local == RunStatus.ok
    # nothing was written into the (read-only) dataset, and the container is gone
    assert not any(p.name.startswith(("driver_", "stdout", "stderr", "colmap")) for p in short_sequence.iterdir())
    # (this run's container, by its run label: another test may be running the same image meanwhile)
    label = f"org.forest-slam-harness.run={(tmp_path / 'docker').resolve()}"
    assert docker_engine.containers.list(all=True, filters={"label": label}) == []
    shutil.rmtree(tmp_path / "docker", ignore_errors=True)


def test_harness_run_with_the_docker_backend(built_image, short_sequence, small_vocab, tmp_path: Path) -> None:
    """`harness run --backend docker`: the whole run pipeline (run dir, status, store) with orbslam3 in its image."""
    from typer.testing import CliRunner

    from harness.cli.main import app
    from harness.run.store import ResultsStore
    from runners.orbslam3 import OrbSlam3Runner

    image = built_image("orbslam3")
    assert image == OrbSlam3Runner.docker_image
    res = CliRunner().invoke(app, [
        "run", "--system", "orbslam3", "--dataset", str(short_sequence), "--backend", "docker",
        "--set", "n_features=1500", "--input", f"vocab={small_vocab}", "--out", str(tmp_path / "runs"),
        "--timeout", "600", "--no-appearance", "--json",
    ])  # fmt: skip
    assert res.exit_code == 0, res.output
    (record,) = ResultsStore.under(tmp_path / "runs").query(system="orbslam3")
    assert record.status in {RunStatus.ok, RunStatus.lost, RunStatus.not_initialised}, record
    logs = sorted(p.name for p in Path(record.run_dir).rglob("std*.log"))
    text = "".join(p.read_text(errors="replace") for p in Path(record.run_dir).rglob("std*.log"))
    assert record.system == "orbslam3" and logs, sorted(p.name for p in Path(record.run_dir).rglob("*"))
    assert "Features per image: 1500" in text  # ORB-SLAM3's own log line: it ran, in the image, with our settings
    config = "".join(p.read_text() for p in Path(record.run_dir).glob("config.*"))
    assert "docker" in config and image in config
