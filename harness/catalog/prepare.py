"""Turn a user's download into a catalog dataset under the data root: the canonical layout, or a pointer."""

from __future__ import annotations

import logging
import os
import shutil
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from harness.calibration import Calibration
from harness.catalog.named import (
    SPLIT_OPTION,
    CatalogEntry,
    dataset_dir,
    get_entry,
    prepared_sequences,
    shipped_calibration,
)
from harness.datasets import canonical
from harness.datasets._common import resolve_calibration
from harness.datasets.archive import extract_archive, is_archive
from harness.datasets.layouts import detect_format, open_path
from harness.datasets.sequence import Sequence
from harness.errors import DatasetError
from harness.filelock import exclusive_lock, lock_file, remove_stale_temporaries, temporary_prefix
from harness.formats.calibration_yaml import write_calibration_yaml
from harness.formats.dataset_pointer import write_pointer
from harness.formats.entry_checksum import write_checksum
from harness.formats.gps_csv import write_gps_csv
from harness.formats.tum import write_tum
from harness.progress import ProgressFn, report
from harness.settings import data_root

log = logging.getLogger(__name__)

def prepare_dataset(
    name: str | CatalogEntry,
    from_path: str | Path | None = None,
    progress: ProgressFn | None = None,
    *,
    link: bool = False,
    calibration: str | Path | Calibration | None = None,
    split_s: float | None = None,
    overwrite: bool = False,
    skip_unreadable: bool = False,
    sequence: str | None = None,
    root: Path | None = None,
    **reader_options: Any,
) -> Path:
    """Prepare catalog dataset ``name`` from the user's copy at ``from_path``; return the prepared folder.

    By default every frame is written into the canonical layout (PNG, times.txt, calibration.yaml, ground truth,
    GPS, manifest.json) under ``data_root()/<storage>``; ``link=True`` records a pointer to ``from_path`` instead.
    Archives (.zip, .tar, .tgz) are extracted first. ``split_s`` records the SFU canopy-entry time (seconds from
    the first frame). ``skip_unreadable`` drops frames that fail to decode (counted in manifest.json) instead of
    failing. ``sequence`` prepares one of several sequences of the entry (opened as ``NAME:SEQUENCE``).
    One process prepares a dataset at a time (a lock file beside it); the temporaries of one that was killed are
    removed first. ``progress`` receives the archive members extracted (task ``extract <archive>``), then the
    frames written (task ``prepare <folder>``; ``generate <name>`` for a synthetic entry).
    """
    entry = get_entry(name)
    if entry.format == "synthetic":
        from harness import synth  # on first use only, as in named._open_entry (importing the generator is slow)

        return synth.ensure_dataset(entry.name, root or data_root(), progress=progress)
    if from_path is None:
        raise DatasetError(f"'{entry.name}' needs the path of your download", field="from", hint=entry.how_to_get)
    src = Path(from_path).expanduser().resolve()
    if not src.exists():
        raise DatasetError("path not found", file=src, hint=entry.how_to_get)
    with exclusive_lock(lock_file(dataset_dir(entry, root, sequence))):  # one writer of a dataset at a time
        out = _target_dir(entry, root, sequence, overwrite)
        remove_stale_temporaries(out)  # of this dataset, and of others whose writer died
        source = out.parent / f".{out.name}.source"  # an archive's extraction (a retry starts from an empty one)
        try:
            if is_archive(src):  # (no video suffix is an archive suffix)
                src = extract_archive(src, source, progress)
            fmt = entry.format if entry.format is not None else detect_format(src)
            options = {**entry.reader_options, **reader_options}
            cal = resolve_calibration(Path(calibration) if isinstance(calibration, str) else calibration)
            if cal is not None:
                options["calibration"] = cal
            seq = open_path(src, fmt, **options)
            seq = _with_template_calibration(seq, entry).allow_unreadable(skip_unreadable)
            catalog_options = {SPLIT_OPTION: split_s} if split_s is not None else {}
            if link:
                return _write_pointer(out, src, fmt, options, catalog_options, seq)
            return _write_canonical(out, seq, entry, src, fmt, catalog_options, progress)
        except BaseException:  # nothing half-done is left: the extraction goes with the failed preparation
            shutil.rmtree(source, ignore_errors=True)
            raise


def _target_dir(entry: CatalogEntry, root: Path | None, sequence: str | None, overwrite: bool) -> Path:
    """The folder ``entry`` (or its ``sequence``) is prepared into; DatasetError if it already holds data (unless
    ``overwrite``) or, without ``sequence``, if the entry holds prepared sequences."""
    out = dataset_dir(entry, root, sequence)
    if sequence is None and prepared_sequences(entry, root):
        raise DatasetError(
            f"'{entry.name}' already holds prepared sequences",
            field="sequence",
            expected=", ".join(prepared_sequences(entry, root)),
            hint="pass --sequence NAME",
        )
    # with overwrite, the old copy is replaced only once the new one is complete (_write_canonical / _write_pointer)
    if out.exists() and any(out.iterdir()) and not overwrite:
        label = f"{entry.name}:{sequence}" if sequence else entry.name
        raise DatasetError(f"dataset '{label}' is already prepared", file=out, hint="pass overwrite=True (--overwrite)")
    return out


def _with_template_calibration(seq: Sequence, entry: CatalogEntry) -> Sequence:
    cal = seq.source_calibration
    if cal.placeholder and entry.calibration:
        template = shipped_calibration(entry.calibration)
        log.warning(
            "%s: no calibration given; using calibrations/%s.yaml%s",
            entry.name,
            entry.calibration,
            " (a user_supplied template: pass --calibration FILE)" if template.user_supplied else "",
        )
        return replace(seq, source_calibration=template)
    return seq


def _write_pointer(
    out: Path, src: Path, fmt: str, options: dict[str, Any], catalog_options: dict[str, Any], seq: Sequence
) -> Path:
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    opts = {k: (str(v) if isinstance(v, Path) else v) for k, v in options.items() if k != "calibration"}
    if "calibration" in options:
        write_calibration_yaml(out / canonical.CALIBRATION, seq.source_calibration)
        opts["calibration"] = str(out / canonical.CALIBRATION)
    opts.update(catalog_options)
    record = {
        "path": str(src),
        "format": fmt,
        "options": opts,
        "frames": len(seq),
        "prepared": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    write_pointer(out, record)
    return out


def _write_canonical(
    out: Path,
    seq: Sequence,
    entry: CatalogEntry,
    src: Path,
    fmt: str,
    catalog_options: dict[str, Any],
    progress: ProgressFn | None,
) -> Path:
    """Write every frame to a temporary folder, then rename it into place (no half dataset on a crash); called
    holding the dataset's lock."""
    tmp = out.parent / f"{temporary_prefix(out)}{os.getpid()}"
    stats: dict[str, int] = {}
    total = len(seq)
    try:
        with canonical.CanonicalWriter(tmp, seq.calibration) as writer:
            for k, frame in enumerate(seq.frames(stats), 1):
                writer.write(frame.timestamp_s, frame.image)
                report(progress, f"prepare {out.name}", k, total)
            writer.write_manifest(
                {
                    "dataset": entry.name,
                    "sequence": out.name if out.parent.name == entry.folder else None,
                    "source": str(src),
                    "format": fmt,
                    "frames": total - stats.get("skipped", 0),
                    "skipped_unreadable": stats.get("skipped", 0),
                    "catalog_options": catalog_options,
                    "calibration_user_supplied": seq.calibration.user_supplied,
                    "camera": seq.camera,
                    "ground_truth_positions_only": bool(seq.ground_truth is not None
                                                        and seq.ground_truth.positions_only),
                    "prepared": datetime.now(UTC).isoformat(timespec="seconds"),
                }
            )
        if seq.ground_truth is not None:
            write_tum(tmp / canonical.GROUND_TRUTH, seq.ground_truth)
        if seq.gps is not None:
            write_gps_csv(tmp / canonical.GPS, seq.gps)
        for key, path in seq.extras.items():
            name = canonical.EXTRAS.get(key)
            if name is None or not path.is_file():
                continue
            if key == "exposure_times" and stats.get("skipped"):
                log.warning("%s: %d frames skipped; per-frame exposures not kept", entry.name, stats["skipped"])
                continue
            shutil.copy2(path, tmp / name)
        write_checksum(tmp)  # published with the copy: a later change on disk is refused when it is opened
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    shutil.rmtree(out.parent / f".{out.name}.source", ignore_errors=True)  # extracted archive, now converted
    return out
