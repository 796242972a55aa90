"""A cache entry's checksum: what each of its files held when the entry was written, so that an entry changed or
damaged on disk afterwards is noticed (and the cache computes it again) instead of being served.

Where: ``checksum.json`` inside a folder entry (written into its temporary before the rename that publishes it,
so the two appear together), ``.NAME.checksum`` beside a file entry. The file is one JSON object,
``{"version": 1, "files": {relative path: {"size": bytes, "sha256": hex} | {"size": bytes, "head_tail_sha256":
hex} | {"size": bytes}}}``.

What is hashed, to keep the check cheap on every use of a large entry:

- images (the frames of a dataset, nearly all of its bytes): their size only. A frame cut short or replaced by
  another changes size; a same-size edit is left to the decoder (a truncated or corrupt frame is refused there).
  Modification times are not used: copying or restoring a data root changes them all, and a prepared dataset
  cannot be recomputed from anything the harness holds;
- every other file up to :data:`FULL_HASH_BYTES` (times, calibration, ground truth, GPS, manifests, appearance
  tables, vocabularies): its sha256 in full;
- a larger file: its size and the sha256 of its first and last :data:`EDGE_BYTES`.

A file added to a folder entry, or missing from it, is a change too. An entry without a checksum (written by a
harness before checksums) is adopted once (:func:`verify_entry`): its checksum is written as it is found, with a
message. Recomputing every such entry instead would cost each user their whole cache on upgrade (a synthetic dataset
takes minutes to render, the vocabulary minutes to train, and a prepared dataset cannot be recomputed at all), and
those entries were published by an atomic rename, complete.
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

CHECKSUM = "checksum.json"
VERSION = 1
#: Files up to this size (bytes) are hashed in full.
FULL_HASH_BYTES = 64 * 1024 * 1024
#: Bytes hashed at each end of a larger file.
EDGE_BYTES = 1024 * 1024
#: Files recorded by size only (image frames).
SIZE_ONLY_SUFFIXES = (".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".bmp", ".tif", ".tiff")
#: Files of a folder entry that are not part of it: the checksum itself, and reader-side caches.
_IGNORED = (CHECKSUM,)


def checksum_path(entry: Path) -> Path:
    """Where the checksum of ``entry`` is kept: inside a folder, beside a file."""
    entry = Path(entry)
    return entry / CHECKSUM if entry.is_dir() else entry.with_name(f".{entry.name}.checksum")


def _file_record(path: Path) -> dict[str, Any]:
    size = path.stat().st_size
    if path.suffix.lower() in SIZE_ONLY_SUFFIXES:
        return {"size": size}
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        if size <= FULL_HASH_BYTES:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
            return {"size": size, "sha256": h.hexdigest()}
        h.update(fh.read(EDGE_BYTES))
        fh.seek(size - EDGE_BYTES)
        h.update(fh.read(EDGE_BYTES))
    return {"size": size, "head_tail_sha256": h.hexdigest()}


def entry_files(entry: Path) -> dict[str, dict[str, Any]]:
    """The record of every file of ``entry`` (a folder: every file under it, by path relative to it; a file: by its
    name), as :func:`write_checksum` stores it."""
    entry = Path(entry)
    if not entry.is_dir():
        return {entry.name: _file_record(entry)}
    files = sorted(p for p in entry.rglob("*") if p.is_file() and p.relative_to(entry).as_posix() not in _IGNORED)
    return {p.relative_to(entry).as_posix(): _file_record(p) for p in files}


def write_checksum(entry: Path, files: dict[str, dict[str, Any]] | None = None) -> Path:
    """Record the checksum of ``entry`` (its current files, or ``files`` from :func:`entry_files`); returns the
    checksum file."""
    path = checksum_path(entry)
    record = {"version": VERSION, "files": entry_files(entry) if files is None else files}
    path.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    return path


def read_checksum(entry: Path) -> dict[str, dict[str, Any]] | None:
    """The stored file records of ``entry``; None when it has no checksum file; ValueError when that file is not a
    checksum of this version."""
    path = checksum_path(entry)
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path.name} is not JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("version") != VERSION or not isinstance(data.get("files"), dict):
        raise ValueError(f"{path.name} is not a checksum of version {VERSION}")
    return data["files"]


def difference(stored: dict[str, dict[str, Any]], found: dict[str, dict[str, Any]]) -> str | None:
    """The first difference between two sets of file records, in words; None when they agree."""
    for name in sorted(stored.keys() - found.keys()):
        return f"{name} is missing"
    for name in sorted(found.keys() - stored.keys()):
        return f"{name} was added"
    for name in sorted(stored):
        was, now = stored[name], found[name]
        if was.get("size") != now.get("size"):
            return f"{name} changed size ({was.get('size')} -> {now.get('size')} bytes)"
        if was != now:
            return f"{name} changed (its content differs from the checksum written with it)"
    return None


def verify_entry(entry: Path) -> str | None:
    """Why ``entry`` (a folder or a file) no longer matches its checksum, in words; None when it does. An entry
    without a checksum is adopted: its checksum is written now (a read-only cache keeps it unadopted), with a log
    message. A checksum file that cannot be read counts as a change."""
    entry = Path(entry)
    try:
        stored = read_checksum(entry)
    except (OSError, ValueError) as exc:
        return f"its checksum cannot be read ({exc})"
    try:
        found = entry_files(entry)
    except OSError as exc:
        return f"it cannot be read ({exc.strerror or exc})"
    if stored is None:
        try:
            write_checksum(entry, found)
            log.warning("%s has no checksum (written by an earlier harness): adopted as it is", entry)
        except OSError as exc:
            log.info("%s has no checksum and none can be written (%s)", entry, exc.strerror or exc)
        return None
    return difference(stored, found)
