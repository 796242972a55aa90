"""Fixtures for the run-framework tests: tiny canonical sequences and small real runner classes whose child
processes succeed, crash, hang, exhaust memory or write malformed output (each a real process)."""

from __future__ import annotations

import sqlite3
import sys
import textwrap
from pathlib import Path
from typing import ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from harness.calibration import Calibration
from harness.datasets.canonical import CanonicalWriter
from harness.run.contract import ExecRequest, Runner
from harness.run.store import RUNS_MIGRATIONS
from harness.types.trajectory import Trajectory


def write_tiny_sequence(path: Path, n: int = 30, width: int = 64, height: int = 48, fps: float = 10.0) -> Path:
    """A canonical dir with ``n`` noise images and a ground truth moving 0.1 m per frame along +z."""
    cal = Calibration(name="tiny", width=width, height=height, fx=50.0, fy=50.0, cx=width / 2 - 0.5,
                      cy=height / 2 - 0.5, fps=fps)  # fmt: skip
    rng = np.random.default_rng(0)
    t = np.arange(n) / fps + 100.0
    with CanonicalWriter(path, cal) as writer:
        for ti in t:
            writer.write(float(ti), rng.integers(0, 255, (height, width), dtype=np.uint8))
    from harness.formats.tum import write_tum

    pos = np.stack([0.05 * np.sin(np.arange(n) / 5.0), np.zeros(n), 0.1 * np.arange(n)], axis=1)
    write_tum(path / "groundtruth.tum", Trajectory(t, pos, np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))))
    return path


class ChildParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    tracked_from: float = Field(0.1, description="Fraction of the frames before tracking starts.")
    tracked_until: float = Field(1.0, description="Fraction of the frames after which tracking is lost.")
    scale: float = Field(0.5, description="Scale of the estimate relative to the ground truth.")


ORACLE = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    import numpy as np
    from harness.formats.driver_frames import DriverFramesWriter
    from harness.formats.tum import read_tum
    inp, out, a, b, scale = Path(sys.argv[1]), Path(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
    times = [float(l) for l in (inp / "times.txt").read_text().split()]
    gt = read_tum(inp / "groundtruth.tum")
    n = len(times)
    with DriverFramesWriter(out / "driver_frames.csv") as w:
        for i, t in enumerate(times):
            ok = a * n <= i < b * n
            pose = None
            if ok:
                pose = np.eye(4)
                pose[:3, 3] = gt.positions[i] * scale
            state = "ok" if ok else ("not_initialised" if i < a * n else "lost")
            w.write(i, t, state, 0, 100 if ok else 0, 1.0, pose)
    """
)


class OracleRunner(Runner[ChildParams]):
    """Reports the ground truth (scaled) as its estimate between two fractions of the sequence: a real process
    that follows the driver output contract, for status, metrics and store tests."""

    name: ClassVar[str] = "test_oracle"
    Params: ClassVar[type[BaseModel]] = ChildParams
    code: ClassVar[str] = ORACLE

    def local_version(self) -> str:
        return "oracle-1"

    def build_request(self, seq, params: ChildParams, workdir: Path, input_dir: Path) -> ExecRequest:
        if not (input_dir / "groundtruth.tum").is_file() and seq.ground_truth is not None:
            from harness.formats.tum import write_tum

            write_tum(input_dir / "groundtruth.tum", seq.ground_truth)
        argv = [sys.executable, "-c", self.code, str(input_dir), str(workdir), str(params.tracked_from),
                str(params.tracked_until), str(params.scale)]  # fmt: skip
        return ExecRequest(argv=argv, workdir=workdir, ro_paths=[input_dir])


def _failing(name: str, code: str) -> type[OracleRunner]:
    return type(f"Runner_{name}", (OracleRunner,), {"name": f"test_{name}", "code": code})


# writes 3 frames (flushed), then segfaults
SegfaultRunner = _failing("segfault", ORACLE.replace("with DriverFramesWriter", "times = times[:3]\nwith DriverFramesWriter")
                          + "\nimport ctypes\nctypes.string_at(0)\n")  # fmt: skip
# writes 3 frames, then hangs
HangRunner = _failing("hang", ORACLE.replace("with DriverFramesWriter", "times = times[:3]\nwith DriverFramesWriter")
                      + "\nimport time\ntime.sleep(600)\n")  # fmt: skip
# touches 20 MiB more every few milliseconds until the watchdog kills it
MemoryHogRunner = _failing("memhog", "import time\nx = []\nwhile True:\n    x.append(b'x' * (20 * 2**20))\n    time.sleep(0.005)\n")
# raises MemoryError itself (an allocation failure reported by the process)
AllocFailRunner = _failing("allocfail", "raise MemoryError('cannot allocate the map')\n")
# exits 3 after writing everything
ExitCodeRunner = _failing("exit3", ORACLE + "\nsys.exit(3)\n")
# exit 0 with a pose row of the wrong width
MalformedRunner = _failing("malformed", ORACLE + "\nwith open(out / 'driver_frames.csv', 'a') as f:\n    f.write('99,1e9,ok,0,5,1.0,1,2,3\\n')\n")
# exit 0 but never writes driver_frames.csv
SilentRunner = _failing("silent", "print('did nothing')\n")

TEST_RUNNERS = (OracleRunner, SegfaultRunner, HangRunner, MemoryHogRunner, AllocFailRunner, ExitCodeRunner,
                MalformedRunner, SilentRunner)  # fmt: skip


def store_at_version(path: Path, version: int, work_dir: Path) -> sqlite3.Connection:
    """A results database at ``path`` with the ``runs`` schema as its first ``version`` migrations left it (an
    older harness's store), open in autocommit mode for the caller to fill."""
    conn = sqlite3.connect(path, isolation_level=None)
    conn.execute("CREATE TABLE schema_versions (component TEXT PRIMARY KEY, version INTEGER)")
    for migration in RUNS_MIGRATIONS[:version]:
        if callable(migration):
            migration(conn, work_dir)
        else:
            conn.executescript(migration)
    conn.execute("INSERT INTO schema_versions VALUES ('runs', ?)", (version,))
    return conn
