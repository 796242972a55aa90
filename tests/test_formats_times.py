"""harness.formats.times: every times.txt layout the datasets use, the writer, and the malformed-input errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.errors import DatasetError
from harness.formats.times import read_times, write_times


def test_write_then_read_round_trip(tmp_path: Path) -> None:
    t = 1403636579.7636 + np.arange(5) * 0.05
    path = write_times(tmp_path / "times.txt", t)
    first = path.read_text().splitlines()[0]
    assert first == f"{t[0]:.9f}" and len(first.split(".")[1]) == 9  # %.9f: nanoseconds
    assert np.allclose(read_times(path), t, atol=1e-9, rtol=0)
    exact = write_times(tmp_path / "exact.txt", t, fmt="%.17g")
    assert np.array_equal(read_times(exact), t)
    assert not list(tmp_path.glob("*.tmp*"))  # the temporary file was renamed


@pytest.mark.parametrize("text, expected", [
    ("0.0\n0.5\n1.0\n", [0.0, 0.5, 1.0]),  # KITTI / canonical
    ("# comment\n\n0.0\n0.5\n", [0.0, 0.5]),
    ("00000 1.50 10.0\n00001 1.52 11.0\n00002 1.54 12.0\n", [1.50, 1.52, 1.54]),  # TUM monoVO: id t exposure
    ("1305031102.175304 rgb/1305031102.175304.png\n1305031102.211214 rgb/1305031102.211214.png\n",
     [1305031102.175304, 1305031102.211214]),  # TUM RGB-D list
    ("0.0,a.png\n0.1,b.png\n", [0.0, 0.1]),  # commas
])  # fmt: skip
def test_layouts(tmp_path: Path, text: str, expected: list[float]) -> None:
    (tmp_path / "times.txt").write_text(text)
    assert read_times(tmp_path / "times.txt").tolist() == expected


def test_errors_name_the_file_and_entry(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="times file not found") as exc:
        read_times(tmp_path / "missing.txt")
    assert exc.value.file == str(tmp_path / "missing.txt")
    (tmp_path / "empty.txt").write_text("# nothing\n")
    with pytest.raises(DatasetError, match="times file is empty"):
        read_times(tmp_path / "empty.txt")
    (tmp_path / "bad.txt").write_text("0.0\nabc\n")
    with pytest.raises(DatasetError, match=r"entry 2 \('abc'\) has no timestamp in column 1") as exc:
        read_times(tmp_path / "bad.txt")
    assert exc.value.field == "timestamp"
    (tmp_path / "back.txt").write_text("0.0\n1.0\n0.5\n")
    with pytest.raises(DatasetError, match="non-monotonic timestamps at frames 1 and 2") as exc:
        read_times(tmp_path / "back.txt")
    assert exc.value.expected == "strictly increasing timestamps"
    assert read_times(tmp_path / "back.txt", increasing=False).tolist() == [0.0, 1.0, 0.5]
