"""PLY point clouds: ``x y z [red green blue]`` vertices, ASCII or binary little/big endian (read), binary write."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.errors import RunnerError

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip


def write_ply(path: Path, points: np.ndarray, colours: np.ndarray | None = None) -> Path:
    """Write (N,3) points (metres) and optional (N,3) uint8 RGB colours as binary little-endian PLY."""
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if colours is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    data = np.empty(len(pts), dtype=fields)
    data["x"], data["y"], data["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    if colours is not None:
        col = np.asarray(colours, dtype=np.uint8).reshape(-1, 3)
        data["red"], data["green"], data["blue"] = col[:, 0], col[:, 1], col[:, 2]
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(pts)}"]
    header += ["property float x", "property float y", "property float z"]
    if colours is not None:
        header += ["property uchar red", "property uchar green", "property uchar blue"]
    header.append("end_header")
    path = Path(path)
    with open(path, "wb") as fh:
        fh.write(("\n".join(header) + "\n").encode("ascii"))
        fh.write(data.tobytes())
    return path


def read_ply(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Read the vertex element of a PLY file: (N,3) float64 points and (N,3) uint8 colours or None.

    Only files whose first element is ``vertex`` with scalar properties are supported (what SLAM systems write)."""
    raw = Path(path).read_bytes()
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        raise RunnerError("not a PLY file (no 'ply' magic or 'end_header')", file=path)
    nl = raw.find(b"\n", end)
    header = raw[:end].decode("ascii", errors="replace").splitlines()
    body = raw[nl + 1 :]
    fmt, n, props, in_vertex = None, 0, [], False
    for line in header:
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "format":
            fmt = parts[1]
        elif parts[0] == "element":
            in_vertex = parts[1] == "vertex"
            if in_vertex:
                n = int(parts[2])
            elif n == 0:
                raise RunnerError("the first PLY element is not 'vertex'", file=path)
        elif parts[0] == "property" and in_vertex:
            if parts[1] == "list" or parts[1] not in _PLY_TYPES:
                raise RunnerError(f"unsupported vertex property '{line}'", file=path)
            props.append((parts[2], _PLY_TYPES[parts[1]]))
    names = [p[0] for p in props]
    if not {"x", "y", "z"} <= set(names):
        raise RunnerError("vertex has no x y z properties", file=path, field="vertex")
    if fmt == "ascii":
        rows = body.decode("ascii", errors="replace").split("\n")[:n]
        try:
            table = np.array([[float(v) for v in r.split()[: len(props)]] for r in rows], dtype=np.float64)
        except ValueError as exc:
            raise RunnerError(f"bad ASCII vertex row: {exc}", file=path) from None
        if table.shape != (n, len(props)) and n:
            raise RunnerError(f"expected {n} vertices of {len(props)} values", file=path)
        col = {name: table[:, i] if n else np.zeros(0) for i, name in enumerate(names)}
    elif fmt in ("binary_little_endian", "binary_big_endian"):
        order = "<" if fmt == "binary_little_endian" else ">"
        dt = np.dtype([(name, order + t) for name, t in props])
        if len(body) < n * dt.itemsize:
            raise RunnerError(f"truncated: {n} vertices need {n * dt.itemsize} bytes, found {len(body)}", file=path)
        arr = np.frombuffer(body, dtype=dt, count=n)
        col = {name: arr[name] for name in names}
    else:
        raise RunnerError(f"unknown PLY format '{fmt}'", file=path, expected="ascii or binary_*_endian")
    points = np.stack([col["x"], col["y"], col["z"]], axis=1).astype(np.float64)
    colours = None
    if {"red", "green", "blue"} <= set(names):
        colours = np.stack([col["red"], col["green"], col["blue"]], axis=1).astype(np.uint8)
    return points, colours
