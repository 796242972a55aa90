"""Adding a system as docs/running.md says, with no file of the repository touched: one runner module and its docker
folder outside the repository, registered by an entry point. The new system has an image definition, runs through
``harness.run`` on the local backend with a real driver executable (a script that writes the classic drivers'
output format), and is listed by ``harness systems``; ``.ci/run``'s image step builds it, the docs' systems table
check and the Dockerfile pins check pass with it, and ``git status`` is as before."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from harness.images.build import _build_args, build_context, image_spec
from harness.images.plan import ImageBuild, build_plan, pin_mismatches
from harness.run.api import RunSpec, execute_run
from harness.run.folder import validate_run_dir
from harness.run.system_table import systems_markdown
from harness.run.systems import ENTRY_POINT_GROUP, get_runner, system_names
from tests._run_fixtures import write_tiny_sequence
from tests._systems_fixtures import readme_systems_table, run_ci_image_step

ROOT = Path(__file__).resolve().parents[1]
NAME = "throwaway_slam"

RUNNER = textwrap.dedent(
    '''
    """A throwaway system: the classic runner base, its driver on PATH, its image folder beside this module."""

    from pathlib import Path
    from typing import ClassVar

    from pydantic import BaseModel, ConfigDict, Field

    from harness.calibration import DistortionModel
    from harness.run.contract import ExecRequest
    from harness.run.declaration import Capabilities, Image, LogPattern, NativeOutputs, SystemDeclaration
    from runners._classic import ClassicRunner
    from runners._pacing import PacingParams


    class ThrowawayParams(PacingParams):
        model_config = ConfigDict(extra="forbid")
        points: int = Field(42, ge=1, description="Map points the driver reports at initialisation.")


    class ThrowawayRunner(ClassicRunner[ThrowawayParams]):
        name: ClassVar[str] = "throwaway_slam"
        Params: ClassVar[type[BaseModel]] = ThrowawayParams
        driver: ClassVar[str] = "harness-throwaway_slam-driver"
        description: ClassVar[str] = "a stub driver that reports the ground truth"
        declaration: ClassVar[SystemDeclaration] = SystemDeclaration(
            image=Image(build_args={"STUB_VERSION": "1"}, folder=Path(__file__).parent / "docker" / "throwaway_slam"),
            log_patterns=(LogPattern("initialised", r"initialised with (\\d+) points", "info"),
                          LogPattern("lost", r"^LOST")),
            native=NativeOutputs(keyframes="stub_keyframes.txt"),
            capabilities=Capabilities(pacing=("lockstep", "realtime"),
                                      camera_models=(DistortionModel.none, DistortionModel.radtan)),
        )

        def build_request(self, seq, params: ThrowawayParams, workdir: Path, input_dir: Path) -> ExecRequest:
            return self.request({"input": input_dir, "points": params.points, **params.pacing_options()}, workdir,
                                [input_dir])
    '''
)

# The driver: key=value arguments, the canonical input (times.txt, groundtruth.tum), driver_frames.csv in the
# classic drivers' format (docker/common/harness_driver.h FramesWriter), flushed per frame; no harness import.
DRIVER = textwrap.dedent(
    """
    import sys
    from pathlib import Path

    opt = dict(a.split("=", 1) for a in sys.argv[1:])
    inp, out = Path(opt["input"]), Path(opt["out"])
    times = [float(t) for t in (inp / "times.txt").read_text().split()]
    gt = [l.split() for l in (inp / "groundtruth.tum").read_text().splitlines() if l.strip() and l[0] != "#"]
    print("initialised with", opt["points"], "points", flush=True)
    with open(out / "driver_frames.csv", "w") as f, open(out / "stub_keyframes.txt", "w") as kf:
        f.write("index,timestamp,state,segment,n_tracked_points,process_ms,tx,ty,tz,qx,qy,qz,qw\\n")
        for i, t in enumerate(times):
            if i < 2:
                f.write("%d,%.9f,not_initialised,0,0,1.000,,,,,,,\\n" % (i, t))
            else:
                f.write("%d,%.9f,ok,0,%s,1.000,%s\\n" % (i, t, opt["points"], ",".join(gt[i][1:8])))
                if i % 5 == 0:
                    kf.write("%.9f %s\\n" % (t, " ".join(gt[i][1:8])))
            f.flush()
    print("harness: pacing", opt["pacing"])
    """
)

DOCKERFILE = """ARG BASE_IMAGE=debian:bookworm
FROM ${BASE_IMAGE}
ARG STUB_VERSION=1
ARG HARNESS_SYSTEM=throwaway_slam
ARG HARNESS_UPSTREAM_REF=unknown
ARG HARNESS_VERSION=unknown
ARG HARNESS_SOURCE=packages
LABEL org.forest-slam-harness.system="${HARNESS_SYSTEM}" org.forest-slam-harness.upstream-ref="${HARNESS_UPSTREAM_REF}" \\
      org.forest-slam-harness.version="${HARNESS_VERSION}" org.forest-slam-harness.source="${HARNESS_SOURCE}"
COPY driver /usr/local/bin/harness-throwaway_slam-driver
"""


def add_system(root: Path) -> tuple[Path, Path]:
    """The system's module, its docker folder and its distribution's entry point under ``root/site``; its driver in
    ``root/bin``. Returns (the folder to put on sys.path, the driver's folder)."""
    site, bin_dir = root / "site", root / "bin"
    (site / "docker" / NAME).mkdir(parents=True)
    bin_dir.mkdir()
    (site / f"{NAME}.py").write_text(RUNNER)
    (site / "docker" / NAME / "Dockerfile").write_text(DOCKERFILE)
    driver = f"#!{sys.executable}\n{DRIVER}"
    (site / "docker" / NAME / "driver").write_text(driver)
    dist = site / f"{NAME}-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {NAME}\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\n{NAME} = {NAME}:ThrowawayRunner\n")
    exe = bin_dir / f"harness-{NAME}-driver"
    exe.write_text(driver)
    exe.chmod(0o755)
    return site, bin_dir


def _repo_state() -> str:
    out = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=all"],
                         capture_output=True, text=True)  # fmt: skip
    return out.stdout if out.returncode == 0 else ""


def test_a_system_added_outside_the_repository(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    before = _repo_state()
    site, bin_dir = add_system(tmp_path)
    assert NAME not in system_names()
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}")
    assert NAME in system_names()
    runner = get_runner(NAME)
    assert runner.docker_image == f"forest-slam/{NAME}:" + __import__("harness").__version__
    assert runner.unavailable_reason("local") is None

    # its image definition, from the declaration: the folder beside the module, the build args, the labels
    spec = image_spec(NAME)
    assert spec.context_dir == site / "docker" / NAME and spec.upstream_ref == "STUB_VERSION=1"
    context, refs = build_context(NAME)
    assert refs == {} and len(context) > 0
    args = _build_args(NAME, spec, None, None)
    assert args["STUB_VERSION"] == "1" and args["HARNESS_SYSTEM"] == NAME and args["HARNESS_SOURCE"] == "packages"

    # a real run on the local backend: the driver process, the classic collect, the run directory
    seq = write_tiny_sequence(tmp_path / "tiny", n=30)
    rec = execute_run(RunSpec(system=NAME, dataset=str(seq), backend="local", out_root=tmp_path / "runs",
                              params={"points": 57}, appearance=False))  # fmt: skip
    assert rec.status == "ok", rec.metrics
    m = rec.metrics
    assert m["n_frames"] == 30 and m["n_tracked"] == 28 and m["init_frame"] == 2
    assert m["ate_sim3_rmse"] == pytest.approx(0.0, abs=1e-6)  # the stub reports the ground truth
    events = m["system"]["log_events"]
    assert events["initialised"]["groups"] == ["57"] and "lost" not in events
    assert m["system"]["native_keyframes"] == 5  # frames 5, 10, ..., 25 of stub_keyframes.txt
    assert m["pacing"] == {"mode": "lockstep"}
    config, metrics = validate_run_dir(rec.run_dir)
    assert config.system.name == NAME and metrics.status.value == "ok"

    # `harness systems` lists it, from the entry point alone
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    env.update(PYTHONPATH=os.pathsep.join([str(site), str(ROOT)]), PATH=f"{bin_dir}{os.pathsep}/usr/bin:/bin",
               DOCKER_HOST=f"unix://{tmp_path}/none.sock")  # fmt: skip
    r = subprocess.run([sys.executable, "-m", "harness.cli.main", "systems"], capture_output=True, text=True,
                       env=env, timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    row, note = [line.split() for line in r.stdout.splitlines() if line.split()[:1] == [NAME]]
    assert row[1:4] == ["local", "docker,local", "ready"], r.stdout  # docker first, no engine: local runs it
    assert note[1:3] == ["(docker):", "Docker"], r.stdout  # the table's note says why docker cannot

    # what adding a system once meant editing elsewhere is derived from its declaration: CI builds its image,
    # the docs' table (of the shipped systems) still holds, its Dockerfile's pins are checked
    plan = build_plan()
    assert plan[-1] == ImageBuild(NAME, None)
    proc, builds = run_ci_image_step(tmp_path, [b.source_archive for b in plan if b.source_archive], [site])
    assert proc.returncode == 0 and builds[-1] == f"build --system {NAME} --quiet", proc.stderr
    assert len(builds) == len(plan) and f"built {NAME} in " in proc.stdout
    assert readme_systems_table() == systems_markdown() and NAME not in systems_markdown()
    row = f"| `{NAME}` | docker, local | a stub driver that reports the ground truth | STUB_VERSION=1 |"
    assert row in systems_markdown(system_names()).splitlines()
    assert pin_mismatches(spec) == []
    (spec.context_dir / "Dockerfile").write_text(DOCKERFILE.replace("STUB_VERSION=1", "STUB_VERSION=2"))
    assert pin_mismatches(spec) == [f"{spec.context_dir / 'Dockerfile'}: ARG STUB_VERSION=2, the declaration pins 1"]
    assert _repo_state() == before  # git status: the repository untouched


def test_a_bad_entry_point_is_an_error_naming_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from harness.errors import RunnerError

    site, _ = add_system(tmp_path)
    (site / f"{NAME}-0.1.dist-info" / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\n{NAME} = {NAME}:Nope\n")
    monkeypatch.syspath_prepend(str(site))
    with pytest.raises(RunnerError, match=f"entry point '{NAME} = {NAME}:Nope'"):
        system_names()
