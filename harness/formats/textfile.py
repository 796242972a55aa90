"""The one reader of a user's text file (a run config, a parameter file, a calibration, an experiment): UTF-8,
with a leading byte-order mark stripped (editors on Windows write one; it is not part of the text). A file that is
missing, a directory or not UTF-8 is refused naming the file, and for bad bytes the first one and its offset
("not UTF-8 text (byte 0xff at offset 12)"), never a ``UnicodeDecodeError``."""

from __future__ import annotations

import codecs
from pathlib import Path

from harness.errors import ConfigError, HarnessError, os_error_line


def decode_utf8(data: bytes, source: str | Path | None, error: type[HarnessError] = ConfigError,
                expected: str | None = None) -> str:  # fmt: skip
    """``data`` decoded as UTF-8 without a leading byte-order mark; ``error`` naming ``source``, the first bad
    byte and its offset (0-based, in the file) when it is not UTF-8."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        offset = exc.start + (len(codecs.BOM_UTF8) if data.startswith(codecs.BOM_UTF8) else 0)
        raise error(f"not UTF-8 text (byte 0x{data[offset]:02x} at offset {offset})", file=source,
                    expected=expected or "a UTF-8 text file") from None  # fmt: skip


def read_text_file(path: str | Path, what: str, error: type[HarnessError] = ConfigError,
                   expected: str | None = None) -> str:  # fmt: skip
    """The text of the user's ``what`` file (``"params"``, ``"calibration"``, ...) at ``path``: :func:`decode_utf8`
    of its bytes; ``error`` naming the file when it is missing, a directory or unreadable."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise error(f"{what} file not found", file=path, hint="check the path") from None
    except IsADirectoryError:
        raise error(f"{what} file is a directory", file=path, expected=expected or f"a {what} file") from None
    except OSError as exc:
        raise error(f"cannot read the {what} file: {os_error_line(exc)}", file=path) from None
    return decode_utf8(data, path, error, expected)
