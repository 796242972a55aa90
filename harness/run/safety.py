"""Checks made before a system runs (output root writable, results store sound), and rebuilding a store from the
run directories it indexes (``harness results --rebuild``)."""

from __future__ import annotations

import errno
import logging
import os
import shutil
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from harness.errors import HarnessError, os_error_line, validated
from harness.run.folder import read_config, read_metrics
from harness.run.model import RunRecord, RunSpec
from harness.run.schema import CONFIG, METRICS, RunDirError
from harness.run.store import STORE_NAME, ResultsStore, StoreError

log = logging.getLogger(__name__)

#: Bytes written (and fsync'ed) to probe that the output root takes data, not just an empty file.
PROBE_BYTES = 64 * 1024


class OutputError(HarnessError):
    """The output root cannot be created or written (read-only file system, no space, no permission)."""


def output_error(exc: OSError, what: str, path: Path | str | None = None) -> OutputError:
    """An OSError met while writing ``what`` as one line naming the file (``exc.filename`` unless ``path``)."""
    target = path if path is not None else (exc.filename or None)
    hint = {errno.ENOSPC: "free disk space or choose another --out", errno.EROFS: "choose a writable --out",
            errno.EACCES: "choose a writable --out", errno.EPERM: "choose a writable --out",
            errno.EDQUOT: "free quota or choose another --out"}.get(exc.errno or 0)  # fmt: skip
    return OutputError(f"{what}: {os_error_line(exc)}", file=target, hint=hint)


def check_output_root(out_root: Path) -> None:
    """Create ``out_root`` and prove it takes data: write, fsync and delete a small probe file. Raises
    :class:`OutputError` (read-only, full, not permitted) before anything slow starts."""
    out_root = Path(out_root)
    try:
        out_root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise output_error(exc, "cannot create the output directory", exc.filename or out_root) from None
    probe = out_root / f".write-probe-{os.getpid()}-{time.time_ns()}"
    try:
        with open(probe, "wb") as fh:
            fh.write(b"\0" * PROBE_BYTES)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        raise output_error(exc, "the output directory is not writable", out_root) from None
    finally:
        try:
            probe.unlink(missing_ok=True)
        except OSError:
            pass


def check_store(out_root: Path) -> None:
    """Open (creating when absent) ``out_root/runs.sqlite`` for writing and run ``PRAGMA quick_check``; raises
    :class:`StoreError` for a corrupt, truncated or read-only store."""
    with ResultsStore(Path(out_root) / STORE_NAME, check=True) as store:
        if store.readonly:  # pragma: no cover - readonly=False never opens read-only
            raise StoreError("the results store is read-only", file=store.path)


def preflight(out_root: Path) -> None:
    """Everything about the output that can fail after a run, checked before it: the root takes data and its
    store opens and passes quick_check."""
    check_output_root(out_root)
    check_store(out_root)


# -- rebuilding the store from run directories -------------------------------------------------------------------


@dataclass
class RebuildResult:
    """What ``rebuild_store`` did: rows added, run directories already stored, and directories it could not read."""

    store: Path
    added: list[str] = field(default_factory=list)
    present: int = 0
    skipped: list[tuple[Path, str]] = field(default_factory=list)
    moved_aside: Path | None = None
    reclaimed: list[Path] = field(default_factory=list)  # unfinished folders of killed runs, removed


def record_from_run_dir(run_dir: Path) -> RunRecord:
    """The store row of a finished run directory, read back from its config.yaml and metrics.json; RunDirError
    naming the file and the field for anything missing or invalid."""
    run_dir = Path(run_dir)
    for name in (CONFIG, METRICS):
        if not (run_dir / name).is_file():
            raise RunDirError(f"{name} is missing (the run did not finish writing its folder)", file=run_dir / name)
    config, _ = read_config(run_dir)
    metrics, metrics_data = read_metrics(run_dir)
    try:
        spec = validated(RunSpec, config.spec, RunDirError, file=run_dir / CONFIG)
    except RunDirError as exc:
        raise RunDirError(exc.message, file=exc.file, field=f"spec.{exc.field}" if exc.field else "spec",
                          expected=exc.expected, hint=exc.hint) from None  # fmt: skip
    return RunRecord(
        run_id=config.run.run_id, key=config.run.key, run_dir=run_dir.resolve(), status=metrics.status.value,
        metrics=metrics_data, params=config.params, system=config.system.name, dataset=config.dataset.name,
        repeat=config.run.repeat, version=config.system.version, backend=config.system.backend,
        params_hash=spec.params_hash(), created_at=_utc_seconds(config.run.finished_utc, run_dir / CONFIG),
        input_sha256={name: item.sha256 for name, item in config.resolved_inputs.items()},
    )  # fmt: skip


def _utc_seconds(text: str, file: Path) -> float:
    """Unix time of an ISO 8601 UTC time stamp (``2026-12-18T13:03:07.123456Z``, fraction optional)."""
    try:
        stamp = datetime.fromisoformat(text)
    except (TypeError, ValueError):
        raise RunDirError(f"not an ISO 8601 time: {text!r}", file=file, field="run.finished_utc",
                          expected="e.g. 2026-12-18T13:03:07.000000Z") from None  # fmt: skip
    return (stamp if stamp.tzinfo else stamp.replace(tzinfo=UTC)).timestamp()


def find_run_dirs(root: Path) -> list[Path]:
    """Every run directory under ``root`` (holding metrics.json or config.yaml: one lacking the other is returned
    too, so that it is reported), skipping hidden (temporary, half-written) directories, sorted."""
    out: set[Path] = set()
    root = Path(root)
    for name in (METRICS, CONFIG):
        for path in root.rglob(name):
            rel = path.relative_to(root).parts
            if len(rel) < 2 or any(part.startswith(".") for part in rel[:-1]):
                continue
            out.add(path.parent)
    return sorted(out)


def rebuild_store(root: Path) -> RebuildResult:
    """Re-insert into ``root/runs.sqlite`` every run directory under ``root`` that it lacks (idempotent: rows already
    there are left alone). A store that fails ``quick_check`` or is not a database is moved aside to
    ``runs.sqlite.corrupt-<time>`` first and a new one built from the run directories."""
    root = Path(root).expanduser().resolve()
    if not root.is_dir():
        raise OutputError("no such output directory", file=root)
    check_output_root(root)  # the store and maybe its corrupt predecessor are written here
    path = root / STORE_NAME
    result = RebuildResult(store=path)
    from harness.run.partial import reclaim_partials

    result.reclaimed = reclaim_partials(root)
    try:
        store = ResultsStore(path, check=True)
    except StoreError as exc:
        if "corrupt" not in exc.message:  # read-only, locked, full: nothing to move aside
            raise
        aside = path.with_name(f"{STORE_NAME}.corrupt-{time.strftime('%Y%m%dT%H%M%S')}")
        try:
            path.replace(aside)
            for suffix in ("-wal", "-shm"):
                extra = path.with_name(STORE_NAME + suffix)
                if extra.exists():
                    extra.replace(aside.with_name(aside.name + suffix))
        except OSError as os_exc:
            raise output_error(os_exc, "cannot move the corrupt store aside", path) from None
        log.warning("moved the corrupt store %s to %s", path, aside)
        result.moved_aside = aside
        store = ResultsStore(path, check=True)
    with store:
        have = store.run_ids()
        for run_dir in find_run_dirs(root):
            try:
                record = record_from_run_dir(run_dir)
            except HarnessError as exc:
                result.skipped.append((run_dir, exc.message if exc.file == run_dir else str(exc)))
                continue
            if record.run_id in have:
                result.present += 1
                continue
            store.add(record)
            have.add(record.run_id)
            result.added.append(record.run_id)
    return result


def remove_tree(path: Path) -> None:
    """Delete a directory tree, quietly (used to drop a failed run's temporary directory)."""
    shutil.rmtree(path, ignore_errors=True)
