"""ROS1 ``.bag`` files and ROS2 bag folders through ``rosbags.highlevel.AnyReader``.

Images come from one ``sensor_msgs/Image`` or ``sensor_msgs/CompressedImage`` topic (option ``topic``; by default
the only image topic, else the one with the most messages). Timestamps are the message header stamps, which must
increase in recording order. ``sensor_msgs/NavSatFix`` messages become GPS fixes and a ``sensor_msgs/CameraInfo``
on the image's namespace becomes the calibration when none is given.
"""

from __future__ import annotations

import logging
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import cv2
import numpy as np

from harness.calibration import Calibration, DistortionModel
from harness.datasets._common import ReaderOptions, parse_options, placeholder_calibration, resolve_calibration
from harness.datasets.decode import truncation
from harness.datasets.sequence import FrameSource, Sequence
from harness.errors import DatasetError, FrameReadError
from harness.formats.gps_bag import navsat_fix_row
from harness.formats.times import check_timestamps
from harness.types.gps import GpsFixes

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader

log = logging.getLogger(__name__)

FORMAT = "rosbag"
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
NAVSAT = "sensor_msgs/msg/NavSatFix"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"


class RosbagOptions(ReaderOptions):
    topic: str | None = None
    """Image topic (Image or CompressedImage)."""
    gps_topic: str | None = None
    """NavSatFix topic (default: the first one in the bag)."""
    timestamps: Literal["header", "record"] = "header"
    """'header': message header stamps (camera time); 'record': the bag's receive time (for unset headers)."""


def bag_paths(path: Path) -> list[Path] | None:
    """The paths AnyReader takes for ``path``: one .bag, a ROS2 bag folder, or a folder of .bag files."""
    if path.is_file() and path.suffix == ".bag":
        return [path]
    if path.is_dir() and (path / "metadata.yaml").is_file():
        return [path]
    if path.is_dir():
        bags = sorted(path.glob("*.bag"))
        if bags:
            return bags
    return None


def detect(path: Path) -> bool:
    return bag_paths(path) is not None


def _reader(paths: list[Path]) -> AnyReader:
    """A reader of the bag files ``paths`` (ROS1 message types by default); rosbags is imported on first use."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    return AnyReader(paths, default_typestore=get_typestore(Stores.ROS1_NOETIC))


def _stamp_s(msg: Any) -> float:
    st = msg.header.stamp
    return float(st.sec) + float(st.nanosec) * 1e-9


def _raw_header_stamp_s(raw: bytes | memoryview, is_ros2: bool, deserialize: Any) -> float:
    """The header stamp of an Image / CompressedImage read from the first bytes, without decoding the pixels.

    ROS1: ``uint32 seq, uint32 sec, uint32 nsec`` (little endian). ROS2 CDR: a 4-byte encapsulation header
    (byte 1 = 1 for little endian), then ``int32 sec, uint32 nanosec``. Anything unexpected falls back to a full
    deserialisation.
    """
    buf = bytes(raw[:12])
    if len(buf) == 12:
        if not is_ros2:
            sec, nsec = struct.unpack_from("<II", buf, 4)
            return float(sec) + nsec * 1e-9
        if buf[0] == 0 and buf[1] in (0, 1):
            sec, nsec = struct.unpack_from("<iI" if buf[1] == 1 else ">iI", buf, 4)
            return float(sec) + nsec * 1e-9
    return _stamp_s(deserialize())


_ENCODINGS = {  # encoding -> (dtype, channels, cv2 conversion to grey/BGR or None)
    "mono8": (np.uint8, 1, None),
    "8uc1": (np.uint8, 1, None),
    "mono16": (np.uint16, 1, None),
    "16uc1": (np.uint16, 1, None),
    "bgr8": (np.uint8, 3, None),
    "8uc3": (np.uint8, 3, None),
    "rgb8": (np.uint8, 3, cv2.COLOR_RGB2BGR),
    "bgra8": (np.uint8, 4, cv2.COLOR_BGRA2BGR),
    "rgba8": (np.uint8, 4, cv2.COLOR_RGBA2BGR),
    "bayer_rggb8": (np.uint8, 1, cv2.COLOR_BayerBG2BGR),
    "bayer_bggr8": (np.uint8, 1, cv2.COLOR_BayerRG2BGR),
    "bayer_gbrg8": (np.uint8, 1, cv2.COLOR_BayerGR2BGR),
    "bayer_grbg8": (np.uint8, 1, cv2.COLOR_BayerGB2BGR),
    "yuv422": (np.uint8, 2, cv2.COLOR_YUV2BGR_UYVY),
}


def image_from_msg(msg: Any, msgtype: str) -> np.ndarray:
    """Decode a sensor_msgs Image / CompressedImage into uint8 grey or BGR. Raises ValueError if it cannot."""
    if msgtype.endswith("CompressedImage"):
        data = bytes(msg.data)
        if (problem := truncation(data)) is not None:
            raise ValueError(problem)
        img: np.ndarray | None = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise ValueError(f"compressed data ({msg.format}) cannot be decoded")
    else:
        enc = msg.encoding.lower()
        if enc not in _ENCODINGS:
            raise ValueError(f"unsupported encoding '{msg.encoding}' (expected one of {', '.join(_ENCODINGS)})")
        dtype, ch, conv = _ENCODINGS[enc]
        dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
        row = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.step)
        px = row[:, : msg.width * ch * dt.itemsize].copy().view(dt)
        img = px.reshape(msg.height, msg.width, ch) if ch > 1 else px.reshape(msg.height, msg.width)
        img = img.astype(dtype)
        if conv is not None:
            img = cv2.cvtColor(img, conv)
    if img.dtype == np.uint16:
        img = cv2.convertScaleAbs(img, alpha=255.0 / 65535.0)
    if img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return img


def _pick_topic(path: Path, connections: list, topic: str | None) -> str:
    images: dict[str, int] = {}
    for c in connections:
        if c.msgtype in IMAGE_TYPES:
            images[c.topic] = images.get(c.topic, 0) + c.msgcount
    if not images:
        found = ", ".join(sorted({f"{c.topic} ({c.msgtype})" for c in connections})) or "none"
        raise DatasetError(
            "no image topic in the bag",
            file=path,
            field="topic",
            expected=f"a sensor_msgs Image or CompressedImage topic; topics: {found}",
        )
    if topic is not None:
        if topic not in images:
            raise DatasetError(
                f"topic '{topic}' is not an image topic of the bag",
                file=path,
                field="topic",
                expected=", ".join(sorted(images)),
            )
        return topic
    chosen = max(sorted(images), key=lambda k: images[k])
    if len(images) > 1:
        log.info("%s: image topics %s; using %s (pass topic=... to choose)", path, sorted(images), chosen)
    return chosen


class RosbagSource(FrameSource):
    """Frames of one image topic; a first pass reads the header stamps, frames are decoded in a second pass."""

    def __init__(self, path: Path, topic: str | None = None, timestamps: str = "header"):
        self.path = path
        paths = bag_paths(path)
        if paths is None:
            raise DatasetError(
                "not a rosbag", file=path, expected="a .bag file or a ROS2 bag folder with metadata.yaml"
            )
        self.paths = paths
        stamps: list[float] = []
        try:
            with _reader(paths) as reader:
                self.topic = _pick_topic(path, list(reader.connections), topic)
                conns = [c for c in reader.connections if c.topic == self.topic]
                self.msgtype = conns[0].msgtype
                for conn, record_ns, raw in reader.messages(connections=conns):
                    if timestamps == "record":
                        stamps.append(record_ns * 1e-9)
                    else:
                        decode = lambda raw=raw, typ=conn.msgtype: reader.deserialize(raw, typ)
                        stamps.append(_raw_header_stamp_s(raw, reader.is2, decode))
                self.camera_info = self._camera_info(reader)
        except DatasetError:
            raise
        except Exception as exc:  # rosbags raises its own ReaderError / deserialisation errors
            raise DatasetError(f"cannot read the bag: {exc}", file=path) from None
        t = np.asarray(stamps)
        if timestamps == "header" and len(t) > 1 and np.all(t == t[0]):
            raise DatasetError(
                f"every header stamp on {self.topic} is {t[0]:.9f} s (unset)",
                file=path,
                field=f"{self.topic} header.stamp",
                expected="camera timestamps",
                hint="pass timestamps='record' to use the bag's record times",
            )
        self._t = check_timestamps(t, path, field_name=f"{self.topic} {timestamps} time")

    def _camera_info(self, reader: Any) -> Any:
        ns = self.topic.rsplit("/", 2)[0] if self.topic.count("/") >= 2 else ""
        infos = [c for c in reader.connections if c.msgtype == CAMERA_INFO]
        infos.sort(key=lambda c: (not c.topic.startswith(ns + "/"), c.topic))
        if not infos:
            return None  # (messages(connections=[]) would yield every message)
        for conn, _, raw in reader.messages(connections=infos[:1]):
            return reader.deserialize(raw, conn.msgtype)
        return None

    def timestamps_s(self) -> np.ndarray:
        return self._t

    def read(self, indices: np.ndarray) -> Iterator[tuple[int, np.ndarray | FrameReadError]]:
        wanted = iter(np.asarray(indices, dtype=np.int64).tolist())
        nxt = next(wanted, None)
        if nxt is None:
            return
        with _reader(self.paths) as reader:
            conns = [c for c in reader.connections if c.topic == self.topic]
            for k, (conn, _, raw) in enumerate(reader.messages(connections=conns)):
                if k != nxt:
                    continue
                try:
                    img = image_from_msg(reader.deserialize(raw, conn.msgtype), conn.msgtype)
                except Exception as exc:  # a damaged message is one unreadable frame
                    yield k, FrameReadError(f"message {k} on {self.topic}: {exc}", file=self.path)
                else:
                    yield k, img
                nxt = next(wanted, None)
                if nxt is None:
                    return


def calibration_from_camera_info(msg: Any, name: str) -> Calibration | None:
    """sensor_msgs/CameraInfo (plumb_bob / equidistant) -> Calibration; None if it holds no intrinsics."""
    k_field = msg.k if hasattr(msg, "k") else msg.K  # ROS2 names the fields k/d, ROS1 K/D
    K = np.asarray(k_field, dtype=float).reshape(3, 3)
    if K[0, 0] <= 0 or msg.width <= 0:
        return None
    d = [float(v) for v in (msg.d if hasattr(msg, "d") else msg.D)]
    model = msg.distortion_model
    if not any(d):
        dist, d = DistortionModel.none, []
    elif model in ("plumb_bob", "radtan") and (len(d) in (4, 5) or not any(d[5:])):
        dist, d = DistortionModel.radtan, d[:5] if len(d) >= 5 and d[4] else d[:4]
    elif model in ("equidistant", "fisheye") and len(d) == 4:
        dist = DistortionModel.equidistant
    else:
        log.warning("CameraInfo distortion model '%s' with %d coefficients is not supported", model, len(d))
        return None
    return Calibration.from_dict(
        dict(name=name, width=int(msg.width), height=int(msg.height), fx=K[0, 0], fy=K[1, 1], cx=K[0, 2],
             cy=K[1, 2], distortion=dist, distortion_coeffs=d),
        source=name,
    )


def read_navsat(paths: list[Path], path: Path, topic: str | None) -> GpsFixes | None:
    """Every ``sensor_msgs/NavSatFix`` of the bag's first such topic (or of ``topic``) as it was recorded, fixes
    without a fix included (:func:`harness.formats.gps_bag.navsat_fix_row`); None for a bag without one."""
    rows = []
    with _reader(paths) as reader:
        conns = [c for c in reader.connections if c.msgtype == NAVSAT and (topic is None or c.topic == topic)]
        if topic is not None and not conns:
            raise DatasetError(f"no NavSatFix topic '{topic}'", file=path, field="gps_topic")
        conns = conns[:1] if topic is None else conns
        if not conns:
            return None
        for conn, _, raw in reader.messages(connections=conns):
            rows.append(navsat_fix_row(reader.deserialize(raw, conn.msgtype)))
    if not rows:
        return None
    a = np.asarray(rows, dtype=float)
    return GpsFixes(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4])


def open_rosbag(path: Path, **options: Any) -> Sequence:
    opts = parse_options(RosbagOptions, options, FORMAT)
    source = RosbagSource(path, topic=opts.topic, timestamps=opts.timestamps)
    cal = resolve_calibration(opts.calibration)
    if cal is None and source.camera_info is not None:
        cal = calibration_from_camera_info(source.camera_info, name=f"{path.stem} {source.topic} CameraInfo")
    if cal is None:
        first = next(iter(source.read(np.array([0]))))[1]
        if isinstance(first, FrameReadError):
            raise first
        cal = placeholder_calibration(first.shape[1], first.shape[0], path)
    gps = read_navsat(source.paths, path, opts.gps_topic)
    return Sequence(source, cal, name=path.stem, gps=gps)
