"""harness.formats.ply: PLY point clouds through plyfile, ASCII and binary, written and read in tmp_path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.errors import RunnerError
from harness.formats.ply import read_ply, write_ply

HEADER = "ply\nformat {fmt} 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\n"


@pytest.mark.parametrize("text", [False, True])
def test_round_trip_with_and_without_colours(tmp_path: Path, text: bool) -> None:
    pts = np.random.default_rng(0).normal(size=(100, 3))
    rgb = np.random.default_rng(1).integers(0, 256, (100, 3), dtype=np.uint8)
    p, c = read_ply(write_ply(tmp_path / "c.ply", pts, rgb, text=text))
    assert p.dtype == np.float64 and np.array_equal(p, pts.astype(np.float32).astype(np.float64))
    assert c is not None and c.dtype == np.uint8 and np.array_equal(c, rgb)
    p, c = read_ply(write_ply(tmp_path / "n.ply", pts, text=text))
    assert c is None and p.shape == (100, 3)
    head = (tmp_path / "n.ply").read_bytes()[:60]
    assert (b"format ascii" in head) == text and (b"binary_little_endian" in head) != text
    p, c = read_ply(write_ply(tmp_path / "e.ply", np.zeros((0, 3)), text=text))
    assert p.shape == (0, 3) and c is None


def test_reads_big_endian_and_files_users_bring(tmp_path: Path) -> None:
    data = np.array([(1.0, 2.0, 3.0, 7), (4.0, 5.0, 6.0, 8)], dtype=[("x", ">f8"), ("y", ">f8"), ("z", ">f8"),
                                                                      ("red", "u1")])
    header = ("ply\nformat binary_big_endian 1.0\ncomment from a scanner\nelement vertex 2\nproperty double x\n"
              "property double y\nproperty double z\nproperty uchar red\nend_header\n")
    (tmp_path / "be.ply").write_bytes(header.encode() + data.tobytes())
    p, c = read_ply(tmp_path / "be.ply")
    assert p.tolist() == [[1, 2, 3], [4, 5, 6]] and c is None  # red alone is not a colour
    # a mesh: faces before the vertices and a list property on the vertex element
    (tmp_path / "mesh.ply").write_text(
        "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nelement vertex 3\n"
        "property float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
        "property uchar blue\nproperty list uchar float extra\nend_header\n3 0 1 2\n"
        "0 0 0 255 0 0 1 9\n1 0 0 0 255 0 0\n0 1 0 0 0 255 2 1 1\n")
    p, c = read_ply(tmp_path / "mesh.ply")
    assert p.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]] and c is not None and c.tolist()[2] == [0, 0, 255]


def test_malformed_files_name_the_file(tmp_path: Path) -> None:
    (tmp_path / "junk.ply").write_bytes(b"not a ply file at all")
    with pytest.raises(RunnerError, match=r"junk\.ply: not a valid PLY file.*expected a PLY file"):
        read_ply(tmp_path / "junk.ply")
    (tmp_path / "short.ply").write_text(HEADER.format(fmt="ascii", n=2) + "end_header\n1 2 3\n4 5\n")
    with pytest.raises(RunnerError, match=r"short\.ply: not a valid PLY file.*row 1"):
        read_ply(tmp_path / "short.ply")
    raw = write_ply(tmp_path / "cut.ply", np.ones((10, 3))).read_bytes()
    (tmp_path / "cut.ply").write_bytes(raw[:-5])
    with pytest.raises(RunnerError, match=r"cut\.ply: not a valid PLY file.*early end-of-file"):
        read_ply(tmp_path / "cut.ply")
    (tmp_path / "noxyz.ply").write_text("ply\nformat ascii 1.0\nelement vertex 1\nproperty float u\nend_header\n1\n")
    with pytest.raises(RunnerError, match=r"field 'vertex': vertex has no x y z properties"):
        read_ply(tmp_path / "noxyz.ply")
    (tmp_path / "faces.ply").write_text("ply\nformat ascii 1.0\nelement face 0\n"
                                        "property list uchar int vertex_indices\nend_header\n")
    with pytest.raises(RunnerError, match=r"field 'vertex': no 'vertex' element"):
        read_ply(tmp_path / "faces.ply")
    with pytest.raises(RunnerError, match=r"absent\.ply: cannot read PLY"):
        read_ply(tmp_path / "absent.ply")
