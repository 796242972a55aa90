"""Extraction of a downloaded dataset archive (zip or tar) into a folder of its own: every entry is checked before
anything is written, and one that is a link (symbolic or hard), a device or pipe, an absolute path or a path that
would land outside the folder (``..``) is refused by name, for zip as for tar. A dataset is regular files and
folders; a link in an archive from the network can point anywhere on this machine, so none is followed or made."""

from __future__ import annotations

import shutil
import stat
import tarfile
import zipfile
from pathlib import Path, PurePosixPath

from harness.errors import DatasetError
from harness.progress import ProgressFn, report

ARCHIVE_SUFFIXES = (".zip", ".tar", ".tgz", ".tar.gz", ".tar.bz2", ".tar.xz")
EXPECTED = "regular files and folders inside the archive's own folder"


def is_archive(path: Path) -> bool:
    name = path.name.lower()
    return path.is_file() and any(name.endswith(s) for s in ARCHIVE_SUFFIXES)


def _check_name(archive: Path, name: str) -> None:
    """Refuse an entry name that is absolute or climbs out of the extraction folder."""
    pure = PurePosixPath(name.replace("\\", "/"))
    if pure.is_absolute() or (pure.parts and pure.parts[0].endswith(":")) or ".." in pure.parts:
        raise DatasetError(f"archive entry '{name}' would land outside the extraction folder", file=archive,
                           expected=EXPECTED)  # fmt: skip


def _refuse(archive: Path, name: str, what: str) -> DatasetError:
    return DatasetError(f"archive entry '{name}' is {what}; refused", file=archive, expected=EXPECTED)


def _zip_entries(archive: Path, zf: zipfile.ZipFile) -> list[zipfile.ZipInfo]:
    entries = zf.infolist()
    for info in entries:
        _check_name(archive, info.filename)
        mode = info.external_attr >> 16
        if stat.S_ISLNK(mode):
            raise _refuse(archive, info.filename, "a symbolic link")
        if mode and stat.S_IFMT(mode) not in (0, stat.S_IFREG, stat.S_IFDIR):
            raise _refuse(archive, info.filename, "not a regular file or folder")
    return entries


def _tar_members(archive: Path, tf: tarfile.TarFile) -> list[tarfile.TarInfo]:
    members = tf.getmembers()
    for m in members:
        _check_name(archive, m.name)
        if m.issym():
            raise _refuse(archive, m.name, f"a symbolic link (to '{m.linkname}')")
        if m.islnk():
            raise _refuse(archive, m.name, f"a hard link (to '{m.linkname}')")
        if not (m.isfile() or m.isdir()):
            raise _refuse(archive, m.name, "not a regular file or folder")
    return members


def extract_archive(archive: Path, dest: Path, progress: ProgressFn | None = None) -> Path:
    """Extract a zip or tar archive into ``dest``, a folder of its own that is emptied first (an earlier
    extraction's files never survive); return the single top-level folder if there is one. A refused entry
    (module docstring) or an unreadable archive is a DatasetError naming the archive and the entry, and leaves no
    ``dest`` behind."""
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    try:
        if archive.name.lower().endswith(".zip"):
            with zipfile.ZipFile(archive) as zf:
                entries = _zip_entries(archive, zf)
                for i, entry in enumerate(entries, 1):
                    zf.extract(entry, dest)
                    report(progress, f"extract {archive.name}", i, len(entries))
        else:
            with tarfile.open(archive) as tf:
                members = _tar_members(archive, tf)
                for i, m in enumerate(members, 1):
                    tf.extract(m, dest, filter="data")
                    report(progress, f"extract {archive.name}", i, len(members))
    except (zipfile.BadZipFile, tarfile.TarError, OSError) as exc:
        shutil.rmtree(dest, ignore_errors=True)
        raise DatasetError(f"cannot extract archive: {exc}", file=archive) from None
    except BaseException:
        shutil.rmtree(dest, ignore_errors=True)
        raise
    tops = [p for p in dest.iterdir() if not p.name.startswith(".")]
    return tops[0] if len(tops) == 1 and tops[0].is_dir() else dest
