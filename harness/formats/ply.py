"""PLY point clouds through :mod:`plyfile`: the ``vertex`` element's ``x y z [red green blue]`` (any other elements
and properties are read and ignored). Reads ASCII and binary little/big endian; writes binary little endian, or
ASCII with ``text=True``. Errors are :class:`~harness.errors.RunnerError` naming the file."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from plyfile import PlyData, PlyElement, PlyParseError

from harness.errors import RunnerError

EXPECTED = "a PLY file whose 'vertex' element has x y z [red green blue]"


def write_ply(path: Path, points: np.ndarray, colours: np.ndarray | None = None, *, text: bool = False) -> Path:
    """Write (N,3) points (metres, stored as float32) and optional (N,3) uint8 RGB colours."""
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if colours is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    data = np.empty(len(pts), dtype=fields)
    data["x"], data["y"], data["z"] = pts.T
    if colours is not None:
        data["red"], data["green"], data["blue"] = np.asarray(colours, dtype=np.uint8).reshape(-1, 3).T
    path = Path(path)
    PlyData([PlyElement.describe(data, "vertex")], text=text, byte_order="<").write(str(path))
    return path


def read_ply(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """The ``vertex`` element of a PLY file: (N,3) float64 points and (N,3) uint8 colours (None without red green
    blue)."""
    path = Path(path)
    try:
        with warnings.catch_warnings():  # numpy warns on an ASCII element of 0 rows
            warnings.simplefilter("ignore", UserWarning)
            ply = PlyData.read(str(path))
    except PlyParseError as exc:
        raise RunnerError(f"not a valid PLY file: {exc}", file=path, expected=EXPECTED) from None
    except (OSError, ValueError) as exc:
        raise RunnerError(f"cannot read PLY: {exc}", file=path, expected=EXPECTED) from None
    if "vertex" not in ply:
        raise RunnerError("no 'vertex' element", file=path, field="vertex", expected=EXPECTED)
    vertex = ply["vertex"].data
    names = set(vertex.dtype.names or ())
    if not {"x", "y", "z"} <= names:
        raise RunnerError("vertex has no x y z properties", file=path, field="vertex", expected=EXPECTED)
    points = np.column_stack([vertex["x"], vertex["y"], vertex["z"]]).astype(np.float64).reshape(-1, 3)
    colours = None
    if {"red", "green", "blue"} <= names:
        colours = np.column_stack([vertex["red"], vertex["green"], vertex["blue"]]).astype(np.uint8).reshape(-1, 3)
    return points, colours
