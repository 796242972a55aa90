"""Nothing finished gets lost and nothing half-written is left: read-only, full, corrupt and truncated stores and
output directories, all checked before the system runs; run directories renamed into place when complete; a store
row that cannot be written keeps the run and `harness results --rebuild` re-imports it.

Read-only and full file systems are real: a read-only bind mount and a small tmpfs (the tests run as root, which
ignores permission bits, so chmod alone would prove nothing); permission bits are exercised by a child process
that drops to the ``nobody`` user. Runs use the oracle runner (a real child process) and one real ORB-SLAM3 run.
"""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from harness.run.api import InputOptions, RunSpec, execute_run
from harness.run.folder import validate_run_dir
from harness.run.safety import find_run_dirs, rebuild_store
from harness.run.store import STORE_NAME, ResultsStore, StoreError
from runners import registry
from tests._run_fixtures import ORACLE, OracleRunner, write_tiny_sequence

REPO = Path(__file__).resolve().parents[1]

# an oracle that, once its output is written, overwrites the results store of its output root with garbage: the
# run finishes, then storing its row fails (the store was sound when the run was checked before it started)
STORE_BREAKER = ORACLE + (
    "\nstore = out.parents[3] / 'runs.sqlite'\n"
    "store.write_bytes(b'this is not a database' * 100)\n"
    "for extra in ('runs.sqlite-wal', 'runs.sqlite-shm'):\n"
    "    (out.parents[3] / extra).unlink(missing_ok=True)\n"
)
StoreBreakerRunner = type("Runner_storebreak", (OracleRunner,), {"name": "test_storebreak", "code": STORE_BREAKER})


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_tiny_sequence(tmp_path_factory.mktemp("tiny") / "tiny", n=20, width=160, height=120)


@pytest.fixture(autouse=True)
def _registered(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(registry.SYSTEMS, OracleRunner.name, OracleRunner)
    monkeypatch.setitem(registry.SYSTEMS, StoreBreakerRunner.name, StoreBreakerRunner)


def cli(argv: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> tuple[int, str, str]:
    """Run the real entry point (harness.cli.main.main) in this process: (exit code, stdout, stderr)."""
    from harness.cli.main import main

    monkeypatch.setattr(sys, "argv", ["harness", *argv])
    capsys.readouterr()
    try:
        main()
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err and lines[0].startswith("error: ")
    return lines[0]


def tree(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` with its bytes (directories as empty markers)."""
    out: dict[str, bytes] = {}
    for p in sorted(Path(root).rglob("*")):
        out[str(p.relative_to(root))] = p.read_bytes() if p.is_file() else b"<dir>"
    return out


def _mount(*args: str) -> bool:
    return subprocess.run(["mount", *args], capture_output=True).returncode == 0


@contextmanager
def read_only_view(src: Path) -> Iterator[Path]:
    """``src`` bind-mounted read-only at a sibling path (EROFS for every writer, root included)."""
    if os.geteuid() != 0:
        pytest.skip("read-only bind mounts need root")
    dst = src.with_name(src.name + "-ro")
    dst.mkdir()
    if not _mount("--bind", str(src), str(dst)):
        dst.rmdir()
        pytest.skip("mount --bind is not permitted here")
    try:
        if not _mount("-o", "remount,bind,ro", str(dst)):
            pytest.skip("read-only remount is not permitted here")
        yield dst
    finally:
        subprocess.run(["umount", str(dst)], capture_output=True)
        dst.rmdir()


@contextmanager
def full_file_system(path: Path, size_kib: int = 256, leave_kib: int = 0) -> Iterator[Path]:
    """A tmpfs of ``size_kib`` at ``path``, filled until ``leave_kib`` KiB are left (ENOSPC for real)."""
    if os.geteuid() != 0:
        pytest.skip("tmpfs mounts need root")
    path.mkdir()
    if not _mount("-t", "tmpfs", "-o", f"size={size_kib}k", "tmpfs", str(path)):
        path.rmdir()
        pytest.skip("tmpfs mounts are not permitted here")
    try:
        with open(path / "filler", "wb") as fh:
            try:
                fh.write(b"\0" * ((size_kib - leave_kib) * 1024))
                fh.flush()
            except OSError:
                pass
        yield path
    finally:
        subprocess.run(["umount", str(path)], capture_output=True)
        path.rmdir()


def finished_run(tiny: Path, out: Path, repeat: int = 0) -> Path:
    rec = execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=out, repeat=repeat, appearance=False))
    assert rec.status == "ok"
    return rec.run_dir


# -- 1. results on read-only, corrupt, truncated stores ---------------------------------------------------------


def test_results_on_a_read_only_store_stays_queryable(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    out = tmp_path / "out"
    finished_run(tiny, out)
    with read_only_view(out) as ro:
        with pytest.raises(OSError):
            (ro / "probe").write_text("x")  # really read-only
        store = ResultsStore(ro / STORE_NAME, readonly=None, check=True)
        assert store.readonly and store.count() == 1
        with pytest.raises(StoreError, match="read-only"):
            store.add(store.query()[0])
        store.close()
        code, stdout, err = cli(["results", "--out", str(ro), "--json"], capsys, monkeypatch)
        assert code == 0, err
        assert len(json.loads(stdout)) == 1
        # a run into the read-only root is refused before anything runs, in one line naming the root
        code, _, err = cli(["run", "--system", "test_oracle", "--dataset", str(tiny), "--out", str(ro)], capsys,
                           monkeypatch)  # fmt: skip
        line = one_line_error(err)
        assert code == 2 and str(ro) in line and "EROFS" in line


# root without the capabilities that override permission bits: file modes apply to it like to any user
NO_DAC = ["setpriv", "--bounding-set=-dac_override,-dac_read_search", "--inh-caps=-dac_override,-dac_read_search"]


def test_results_on_a_store_this_user_cannot_write(tiny: Path, tmp_path: Path) -> None:
    """Permission bits (file 0444 in a 0555 directory) seen by a process without CAP_DAC_OVERRIDE: the store is
    opened with mode=ro and stays queryable; a run into it is refused before the system starts."""
    import shutil

    if os.geteuid() != 0 or shutil.which("setpriv") is None:
        pytest.skip("needs root and setpriv to drop the permission-override capabilities")
    out = tmp_path / "out"
    finished_run(tiny, out)
    for p in [*out.rglob("*"), out]:
        os.chmod(p, 0o555 if p.is_dir() else 0o444)
    try:
        harness = [*NO_DAC, sys.executable, "-m", "harness"]
        proc = subprocess.run([*harness, "results", "--out", str(out), "--json"], capture_output=True, text=True,
                              cwd=REPO)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert len(json.loads(proc.stdout)) == 1 and "Traceback" not in proc.stderr
        proc = subprocess.run([*harness, "run", "--system", "orbslam3", "--dataset", str(tiny), "--out", str(out),
                               "--no-appearance"], capture_output=True, text=True, cwd=REPO)  # fmt: skip
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1
        assert "not writable" in proc.stderr and "EACCES" in proc.stderr
    finally:
        for p in [out, *out.rglob("*")]:
            os.chmod(p, 0o755 if p.is_dir() else 0o644)


@pytest.mark.parametrize("damage", ["garbage", "truncated_header", "truncated_pages", "empty_pages"])
def test_results_on_a_corrupt_store_is_one_line(tiny: Path, tmp_path: Path, damage: str, capsys, monkeypatch) -> None:
    out = tmp_path / "out"
    for i in range(3):
        finished_run(tiny, out, repeat=i)
    db = out / STORE_NAME
    data = db.read_bytes()
    assert len(data) >= 4 * 4096  # header page + schema + table and index pages
    if damage == "garbage":
        db.write_bytes(b"not a database at all\n" * 200)
    elif damage == "truncated_header":
        db.write_bytes(data[:60])
    elif damage == "truncated_pages":
        db.write_bytes(data[: len(data) - 4096 - 100])  # a cut mid-page
    else:
        db.write_bytes(data[:4096] + b"\0" * (len(data) - 4096))  # the schema and rows zeroed
    code, stdout, err = cli(["results", "--out", str(out)], capsys, monkeypatch)
    line = one_line_error(err)
    assert code == 2 and str(db) in line and "--rebuild" in line
    # rebuild: the corrupt file is moved aside, every run directory re-imported, and again is a no-op
    code, stdout, err = cli(["results", "--out", str(out), "--rebuild"], capsys, monkeypatch)
    assert code == 0, err
    assert "3 run(s) added" in stdout and "moved to" in stdout
    again = rebuild_store(out)
    assert again.added == [] and again.present == 3
    with ResultsStore.under(out) as store:
        assert sorted(r.run_dir for r in store.query()) == sorted(find_run_dirs(out))


# -- 2/3. output checked before the system runs --------------------------------------------------------------


def test_run_into_a_full_output_directory(tiny: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    with full_file_system(tmp_path / "full") as full:
        code, _, err = cli(["run", "--system", "test_oracle", "--dataset", str(tiny), "--out", str(full / "runs"),
                            "--no-appearance"], capsys, monkeypatch)  # fmt: skip
        line = one_line_error(err)
        assert code == 2 and "ENOSPC" in line and str(full / "runs") in line
        assert not (full / "runs" / "test_oracle").exists()


def test_disk_full_while_copying_the_input_leaves_nothing(tiny: Path, tmp_path: Path) -> None:
    """The probe fits but the materialised input frames (input.skip forces a copy) do not: a clean error, and
    neither the temporary run directory nor its copied frames remain."""
    with full_file_system(tmp_path / "full", size_kib=512, leave_kib=320) as full:
        out = full / "runs"
        spec = RunSpec(system="test_oracle", dataset=str(tiny), out_root=out, input=InputOptions(skip=1),
                       appearance=False)  # fmt: skip
        from harness.errors import HarnessError

        with pytest.raises(HarnessError, match="ENOSPC|cannot write image"):  # libpng reports no errno
            execute_run(spec)
        left = [p for p in (out / "test_oracle").rglob("*")] if (out / "test_oracle").exists() else []
        assert [p for p in left if p.is_file()] == []
        assert not any(".partial" in p.name or p.name == "input" for p in left)


def test_corrupt_store_is_refused_before_the_system_runs(tiny: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    earlier = finished_run(tiny, out)
    db = out / STORE_NAME
    db.write_bytes(db.read_bytes()[:5000])
    before = tree(out)
    with pytest.raises(StoreError, match="corrupt"):
        execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=out, repeat=1, appearance=False))
    assert tree(out) == before  # no run directory started, earlier run untouched
    assert earlier.is_dir()


def test_truncated_appearance_cache_entry_is_recomputed_before_the_run(tiny: Path, tmp_path: Path,
                                                                       harness_cache: Path) -> None:  # fmt: skip
    first = execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=tmp_path / "a"))
    key = validate_run_dir(first.run_dir)[0].appearance["cache_key"]
    table = harness_cache / "appearance" / key / "appearance.csv"
    good = table.read_text()
    lines = good.splitlines(keepends=True)
    for cut in (good[: len(good) - len(lines[-1]) // 2], "".join(lines[:8])):  # mid-line, then a line boundary
        table.write_text(cut)
        rec = execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=tmp_path / "b"))
        assert rec.status == "ok"
        assert table.read_text() == good  # recomputed, identical
        assert (rec.run_dir / "frames.csv").read_text() == (first.run_dir / "frames.csv").read_text()


# -- 4. nothing finished is lost ------------------------------------------------------------------------------


def test_store_failure_after_the_run_keeps_the_run_and_rebuild_imports_it(tiny: Path, tmp_path: Path, capsys,
                                                                           monkeypatch) -> None:  # fmt: skip
    out = tmp_path / "out"
    earlier = finished_run(tiny, out)
    code, _, err = cli(["run", "--system", "test_storebreak", "--dataset", str(tiny), "--out", str(out),
                        "--no-appearance"], capsys, monkeypatch)  # fmt: skip
    line = one_line_error(err)
    assert code == 2 and "finished (ok)" in line and "directory is complete" in line
    assert f"harness results --rebuild --out {out}" in line
    kept = [d for d in find_run_dirs(out) if d != earlier]
    assert len(kept) == 1 and kept[0].name in line
    validate_run_dir(kept[0])  # every file of the run is there
    assert not list(out.rglob(".*.partial"))
    code, stdout, err = cli(["results", "--out", str(out), "--rebuild"], capsys, monkeypatch)
    assert code == 0 and "2 run(s) added" in stdout, err
    code, stdout, err = cli(["results", "--out", str(out), "--json"], capsys, monkeypatch)
    rows = json.loads(stdout)
    assert {r["run_id"] for r in rows} == {earlier.name, kept[0].name}
    assert {r["system"] for r in rows} == {"test_oracle", "test_storebreak"}


def test_run_directory_appears_only_when_complete(tiny: Path, tmp_path: Path) -> None:
    """While the system runs, only a hidden temporary directory exists; the final name appears complete."""
    import threading
    import time

    out = tmp_path / "out"
    seen: list[list[str]] = []
    stop = threading.Event()

    def watch() -> None:
        while not stop.is_set():
            d = out / "test_oracle" / "tiny"
            if d.is_dir():
                for child in d.iterdir():
                    names = sorted(p.name for p in child.iterdir()) if child.is_dir() else []
                    seen.append([child.name, *names])
            time.sleep(0.005)

    t = threading.Thread(target=watch)
    t.start()
    try:
        rec = execute_run(RunSpec(system="test_oracle", dataset=str(tiny), out_root=out, input=InputOptions(skip=1),
                                  appearance=False))  # fmt: skip
    finally:
        stop.set()
        t.join()
    assert any(s[0].startswith(".") and s[0].endswith(".partial") for s in seen)
    final = [s for s in seen if s[0] == rec.run_dir.name]
    assert all("metrics.json" in s and "config.yaml" in s for s in final)
    assert not (rec.run_dir / "work" / "input").exists()  # copied frames removed once the run is complete
    config = validate_run_dir(rec.run_dir)[0]
    assert ".partial" not in " ".join(config.system.argv)


def test_failed_run_leaves_no_copied_frames(tiny: Path, tmp_path: Path) -> None:
    """A runner that raises after materialising its input: the copied frames and temporary directory go."""

    class Raises(OracleRunner):
        name = "test_raises"

        def prepare(self, seq, params, workdir: Path):  # type: ignore[no-untyped-def]
            super().prepare(seq, params, workdir)
            assert (workdir / "input" / "images").is_dir()
            from harness.errors import RunnerError

            raise RunnerError("settings could not be written")

    registry.SYSTEMS["test_raises"] = Raises
    try:
        out = tmp_path / "out"
        with pytest.raises(Exception, match="settings could not be written"):
            execute_run(RunSpec(system="test_raises", dataset=str(tiny), out_root=out, input=InputOptions(skip=2),
                                appearance=False))  # fmt: skip
        left = [p for p in out.rglob("*") if not p.name.startswith(STORE_NAME)]
        assert [p for p in left if p.is_file()] == []
        assert not any(p.name == "input" or p.name.endswith(".partial") for p in left)
    finally:
        registry.SYSTEMS.pop("test_raises", None)


def test_rebuild_is_idempotent_and_skips_half_written(tiny: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    dirs = [finished_run(tiny, out, repeat=i) for i in range(2)]
    half = dirs[0].with_name(".20990101T000000-deadbeef-r0-0000.partial")
    half.mkdir()
    (half / "metrics.json").write_text((dirs[0] / "metrics.json").read_text())
    (half / "config.yaml").write_text((dirs[0] / "config.yaml").read_text())
    broken = dirs[0].with_name("20990101T000000-deadbeef-r9-0001")
    broken.mkdir()
    (broken / "metrics.json").write_text("{")
    (broken / "config.yaml").write_text("run: {}")
    with sqlite3.connect(out / STORE_NAME) as conn:
        conn.execute("DELETE FROM runs WHERE run_id = ?", (dirs[1].name,))
    result = rebuild_store(out)
    assert result.added == [dirs[1].name] and result.present == 1
    assert [p for p, _ in result.skipped] == [broken]
    with ResultsStore.under(out) as store:
        rebuilt = store.get(dirs[1].name)
        assert rebuilt is not None and rebuilt.status == "ok" and rebuilt.run_dir == dirs[1]
        orig = json.loads((dirs[1] / "metrics.json").read_text())
        assert rebuilt.metrics == orig
        assert rebuilt.key == RunSpec(system="test_oracle", dataset=str(tiny), out_root=out, repeat=1,
                                      appearance=False).key("oracle-1")  # fmt: skip
    assert rebuild_store(out).added == []


def test_a_run_directory_of_an_earlier_version_still_reads(tiny: Path, tmp_path: Path) -> None:
    """A config.yaml as earlier versions wrote it (the vocabulary at its top level, the spec's vocab beside its
    params): the folder validates, the vocabulary is its resolved input, and the store rebuilt from it has the row
    the run stored, with the checksum."""
    import yaml

    out = tmp_path / "out"
    run_dir = finished_run(tiny, out)
    with ResultsStore.under(out) as store:
        stored = store.get(run_dir.name)
    data = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert "resolved_inputs" in data and "vocabulary" not in data
    vocabulary = {"path": "/data/ORBvoc.txt", "sha256": "ef" * 32, "k": 10, "levels": 6}
    earlier = {k: v for k, v in data.items() if k != "resolved_inputs"} | {"vocabulary": vocabulary}
    earlier["spec"] = {**data["spec"], "vocab": None}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(earlier, sort_keys=False))
    config, _ = validate_run_dir(run_dir)
    item = config.resolved_inputs["vocabulary"]
    assert (item.path, item.sha256, item.details) == ("/data/ORBvoc.txt", "ef" * 32, {"k": 10, "levels": 6})
    (out / STORE_NAME).unlink()
    assert rebuild_store(out).added == [run_dir.name]
    with ResultsStore.under(out) as store:
        rebuilt = store.get(run_dir.name)
    assert stored is not None and rebuilt is not None
    assert rebuilt.input_sha256 == {"vocabulary": "ef" * 32}
    assert rebuilt.model_dump(exclude={"input_sha256", "created_at"}) == stored.model_dump(
        exclude={"input_sha256", "created_at"})


@pytest.mark.slow
def test_orbslam3_run_kept_when_the_store_breaks(tmp_path: Path, harness_cache: Path, capsys, monkeypatch) -> None:
    """A real ORB-SLAM3 run whose store is broken while it runs (by a concurrent writer of garbage): the run's
    directory is complete, the error is one line, and --rebuild brings the row back."""
    import threading
    import time

    from harness.vocab import default_vocabulary
    from tests._run_seq import clean_sequence

    seq = clean_sequence(harness_cache)
    vocab = default_vocabulary(images=[seq])
    out = tmp_path / "out"
    stop = threading.Event()

    def break_store_once_running() -> None:
        while not stop.is_set():
            if list(out.glob("orbslam3/*/.*.partial/work/driver_frames.csv")):
                (out / STORE_NAME).write_bytes(b"garbage " * 1000)
                for extra in ("-wal", "-shm"):
                    Path(str(out / STORE_NAME) + extra).unlink(missing_ok=True)
                return
            time.sleep(0.02)

    t = threading.Thread(target=break_store_once_running)
    t.start()
    try:
        code, _, err = cli(["run", "--system", "ORBSLAM3", "--dataset", str(seq), "--set", "input.head=60",
                            "--input", f"vocab={vocab}", "--out", str(out), "--no-appearance"], capsys, monkeypatch)  # fmt: skip
    finally:
        stop.set()
        t.join()
    line = one_line_error(err)
    assert code == 2 and "directory is complete" in line and "--rebuild" in line
    (kept,) = find_run_dirs(out)
    config, metrics = validate_run_dir(kept)
    assert metrics.n_frames == 60 and config.system.name == "orbslam3"
    code, stdout, err = cli(["results", "--out", str(out), "--rebuild"], capsys, monkeypatch)
    assert code == 0 and "1 run(s) added" in stdout, err
    with ResultsStore.under(out) as store:
        assert store.get(kept.name).metrics["n_frames"] == 60
