"""Numeric text tables (whitespace- or comma-separated, ``#`` comments): the file checks and the fast loader shared
by the trajectory and times readers. Errors are :class:`~harness.errors.TrajectoryError` naming the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.errors import TrajectoryError

QUAT_NORM_TOL = 1e-3  # |norm - 1| beyond this is refused, not normalised silently
TEXT_EXPECTED = "a text file (tum, kitti or euroc)"


def check_text_file(path: Path, expected: str = TEXT_EXPECTED) -> None:
    """Refuse a missing path, a directory or a binary file (an image, an archive) with a clean error."""
    if path.is_dir():
        raise TrajectoryError("is a directory, not a trajectory file", file=path, expected=expected,
                              hint="pass the trajectory file inside it")
    if not path.is_file():
        raise TrajectoryError("file does not exist", file=path, hint="check the path")
    with path.open("rb") as f:
        head = f.read(4096)
    if b"\x00" in head or head.startswith((b"\x89PNG", b"\xff\xd8", b"PK\x03\x04", b"\x1f\x8b")):
        raise TrajectoryError("is a binary file, not a trajectory", file=path, expected=expected, hint="check the path")
    try:
        head.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        if exc.start < len(head) - 4:  # not just a multi-byte character cut at the end of the block
            offset = exc.start + (3 if head.startswith(b"\xef\xbb\xbf") else 0)  # past a byte-order mark
            raise TrajectoryError(f"is not UTF-8 text (byte 0x{head[offset]:02x} at offset {offset})", file=path,
                                  expected=expected) from None  # fmt: skip


def data_lines(path: Path) -> list[tuple[int, str]]:
    """The data lines of a checked text file with their 1-based line numbers (comments and blank lines skipped)."""
    check_text_file(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryError(f"cannot read: {exc}", file=path) from exc
    return [(k, ln) for k, ln in enumerate(text.splitlines(), 1) if ln.strip() and not ln.lstrip().startswith("#")]


def load_matrix(path: Path, delimiter: str | None, n_cols: int, exact: bool, what: str,
                numbered: list[tuple[int, str]] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The numbers of the data lines and each row's 1-based line number; ``exact`` wants ``n_cols`` values a row,
    else at least ``n_cols``. ``numbered`` are the lines from :func:`data_lines` when the caller already has them."""
    numbered = data_lines(path) if numbered is None else numbered
    if not numbered:
        raise TrajectoryError("contains no poses", file=path, expected=what, hint="check the file is not empty")
    try:
        mat = np.loadtxt([ln for _, ln in numbered], delimiter=delimiter, ndmin=2, dtype=np.float64)
    except ValueError as exc:
        raise TrajectoryError(_first_bad_line(numbered, delimiter) or f"cannot parse numbers: {exc}", file=path,
                              expected=what) from None  # fmt: skip
    if (exact and mat.shape[1] != n_cols) or mat.shape[1] < n_cols:
        raise TrajectoryError(f"rows have {mat.shape[1]} values", file=path, expected=what,
                              hint="check the format option (--est-format; --ref-format of eval traj)")
    return mat, np.array([k for k, _ in numbered], dtype=np.int64)


def _first_bad_line(numbered: list[tuple[int, str]], delimiter: str | None) -> str | None:
    """What is wrong with the first line that has a value that is not a number, or another number of values than
    the first data line (a line cut short); None when none is found."""
    n_first = len(numbered[0][1].split(delimiter))
    for lineno, line in numbered:
        cells = line.split(delimiter)
        for cell in cells:
            try:
                float(cell)
            except ValueError:
                return f"line {lineno}: '{cell.strip()}' is not a number"
        if len(cells) != n_first:
            return f"line {lineno}: {len(cells)} values, the first data line has {n_first} (a line cut short?)"
    return None


def check_row_lengths(rows: list[list[str]], line_numbers: list[int], path: Path) -> None:
    """Refuse a data row of a CSV table (``rows[0]`` the header) with fewer cells than the header and the longest
    data row have (a file cut mid-row), naming its line."""
    if len(rows) < 2:
        return
    need = min(len(rows[0]), max(len(r) for r in rows[1:]))
    for row, lineno in zip(rows[1:], line_numbers[1:]):
        if len(row) < need:
            raise TrajectoryError(f"line {lineno}: {len(row)} cells, the header has {len(rows[0])} (a line cut short?)",
                                  file=path, expected=f"{need} cells a row")  # fmt: skip


def check_unit_quaternions(quat: np.ndarray, line_numbers: np.ndarray, path: Path, tol: float = QUAT_NORM_TOL) -> None:
    """Refuse quaternions whose norm differs from 1 by more than ``tol`` (a scaled or corrupt rotation), naming the
    first bad line and the count; smaller deviations (rounding of the written digits) are normalised as evo does."""
    q = np.asarray(quat, dtype=np.float64)
    norms = np.sqrt(np.einsum("ij,ij->i", q, q))
    bad = ~(np.abs(norms - 1.0) <= tol)  # NaN counts as bad only when finite checks did not catch it first
    bad &= np.isfinite(norms)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise TrajectoryError(
            f"{int(bad.sum())} of {len(q)} quaternions are not unit (first: line {int(line_numbers[i])}, norm "
            f"{norms[i]:.6g})", file=path, field="quaternion", expected=f"|norm - 1| <= {tol:g}",
            hint="write normalised quaternions (qx qy qz qw); a scaled quaternion is not normalised silently")
