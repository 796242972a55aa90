"""Downloads for catalog entries that have a URL: progress, HTTP Range resume, sha256 verification.

``HARNESS_DATASET_MIRROR`` (a base URL) replaces the host of every catalog URL with a local mirror, keeping the
file name. A host that cannot be reached fails within ``timeout_s`` with a NetworkError.
"""

from __future__ import annotations

import hashlib
import http.client
import logging
import os
import urllib.error
import urllib.request
from pathlib import Path
from urllib.parse import urlparse

from harness.catalog.named import CatalogEntry, get_entry
from harness.catalog.prepare import prepare_dataset
from harness.errors import DatasetError, NetworkError
from harness.progress import ProgressFn, report
from harness.settings import data_root

log = logging.getLogger(__name__)

CHUNK = 1 << 20
MIRROR_ENV = "HARNESS_DATASET_MIRROR"


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(CHUNK), b""):
            h.update(block)
    return h.hexdigest()


def _open(url: str, offset: int, timeout_s: float):
    headers = {"User-Agent": "forest-slam-harness"}
    if offset:
        headers["Range"] = f"bytes={offset}-"
    try:
        return urllib.request.urlopen(urllib.request.Request(url, headers=headers), timeout=timeout_s)
    except urllib.error.HTTPError as exc:
        if exc.code == 416 and offset:
            return None  # the partial file is already complete
        raise NetworkError(f"HTTP {exc.code} {exc.reason}", file=url, expected="HTTP 200 or 206") from None
    except (urllib.error.URLError, TimeoutError, ConnectionError, OSError) as exc:
        reason = getattr(exc, "reason", exc)
        host = urlparse(url).netloc
        raise NetworkError(
            f"cannot reach {host} within {timeout_s:g} s: {reason}",
            file=url,
            hint=f"check the network, or download the file yourself and run `harness dataset prepare`, "
            f"or set {MIRROR_ENV} to a mirror",
        ) from None


def download(
    url: str, dest: Path, sha256: str | None = None, progress: ProgressFn | None = None, timeout_s: float = 10.0
) -> Path:
    """Download ``url`` to ``dest`` (resuming ``dest.part`` with an HTTP Range request), verify its sha256.
    ``progress`` receives the bytes received (task ``download <file>``; total None when the server sends none)."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    if dest.is_file() and (sha256 is None or sha256_file(dest) == sha256):
        return dest
    part = dest.with_name(dest.name + ".part")
    offset = part.stat().st_size if part.is_file() else 0
    resp = _open(url, offset, timeout_s)
    if resp is not None:
        with resp:
            if offset and resp.status != 206:
                log.info("%s ignored the range request; downloading from the start", url)
                offset = 0
            length = resp.headers.get("Content-Length")
            total = offset + int(length) if length is not None else None
            done = offset
            with part.open("ab" if offset else "wb") as fh:
                while True:
                    try:
                        block = resp.read(CHUNK)
                    except (TimeoutError, OSError, http.client.HTTPException) as exc:
                        raise NetworkError(
                            f"download interrupted after {done} bytes: {exc}",
                            file=url,
                            hint="run the same command again to resume",
                        ) from None
                    if not block:
                        break
                    fh.write(block)
                    done += len(block)
                    report(progress, f"download {dest.name}", done, total, unit="bytes")
            if total is not None and done < total:
                raise NetworkError(
                    f"download ended after {done} of {total} bytes",
                    file=url,
                    hint="run the same command again to resume",
                )
    digest = sha256_file(part)
    if sha256 is not None and digest != sha256.lower():
        part.unlink()
        raise NetworkError(
            f"checksum mismatch: got sha256 {digest}",
            file=url,
            field="sha256",
            expected=sha256.lower(),
            hint="the partial file was removed; fetch again",
        )
    part.replace(dest)
    (dest.with_name(dest.name + ".sha256")).write_text(f"{digest}  {dest.name}\n")
    if sha256 is None:
        log.warning("%s: no published checksum; recorded sha256 %s", dest, digest)
    return dest


def resolve_url(entry: CatalogEntry) -> str:
    if entry.url is None:
        raise DatasetError(f"'{entry.name}' has no download URL ({entry.source})", field="url", hint=entry.how_to_get)
    mirror = os.environ.get(MIRROR_ENV)
    if mirror:
        return mirror.rstrip("/") + "/" + Path(urlparse(entry.url).path).name
    return entry.url


def fetch_dataset(
    name: str | CatalogEntry,
    progress: ProgressFn | None = None,
    *,
    timeout_s: float = 10.0,
    root: Path | None = None,
    prepare: bool = True,
    prepare_progress: ProgressFn | None = None,
) -> Path:
    """Download a catalog dataset (resumable, checksummed) and prepare it; return the prepared (or downloaded) path."""
    entry = name if isinstance(name, CatalogEntry) else get_entry(name)
    url = resolve_url(entry)
    # one folder per entry: several datasets publish archives of the same name (TartanAir's image_left.zip)
    dest = (root or data_root()) / "downloads" / entry.name / Path(urlparse(url).path).name
    download(url, dest, entry.sha256, progress, timeout_s)
    if not prepare:
        return dest
    return prepare_dataset(entry, dest, prepare_progress, root=root, overwrite=True)
