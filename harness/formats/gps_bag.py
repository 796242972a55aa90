"""GPS fixes from the ``sensor_msgs/NavSatFix`` messages of a ROS bag. Errors are
:class:`~harness.errors.TrajectoryError` naming the bag."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import TrajectoryError
from harness.types.gps import GpsFixes

#: The message type of a GNSS fix, as ROS 1 and ROS 2 name it.
NAVSAT_TYPES = ("sensor_msgs/msg/NavSatFix", "sensor_msgs/NavSatFix")


def navsat_fix_row(msg: Any) -> tuple[float, float, float, float, float]:
    """One deserialised ``sensor_msgs/NavSatFix``: (header stamp s, latitude deg, longitude deg, altitude m,
    horizontal accuracy m from the covariance; NaN when its type is unknown)."""
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    cov = np.asarray(msg.position_covariance, dtype=np.float64)
    acc = math.sqrt(max((cov[0] + cov[4]) / 2.0, 0.0)) if msg.position_covariance_type > 0 else math.nan
    return (float(stamp), float(msg.latitude), float(msg.longitude), float(msg.altitude), acc)


def read_bag_navsatfix(path: str | Path, topic: str | None = None) -> GpsFixes:
    """``sensor_msgs/NavSatFix`` messages of a ROS 1 ``.bag`` or ROS 2 bag directory (rosbags AnyReader).

    Time = header stamp; fixes with ``status.status < 0`` (no fix) are dropped; accuracy from the covariance
    (NaN when its type is unknown). ``topic`` selects one topic when the bag has several.
    """
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not path.exists():
        raise TrajectoryError("bag does not exist", file=path, hint="check the path")
    rows: list[tuple[float, float, float, float, float]] = []
    n_no_fix = 0
    try:
        with AnyReader([path]) as reader:
            conns = [c for c in reader.connections if c.msgtype in NAVSAT_TYPES]
            topics = sorted({c.topic for c in conns})
            if topic is not None:
                conns = [c for c in conns if c.topic == topic]
            elif len(topics) > 1:
                raise TrajectoryError(f"several NavSatFix topics: {', '.join(topics)}", file=path, field="topic",
                                      hint="choose one with --topic")
            if not conns:
                raise TrajectoryError("no sensor_msgs/NavSatFix messages" + (f" on {topic}" if topic else ""),
                                      file=path, field="topic", expected=", ".join(topics) or "a NavSatFix topic")
            for conn, _t, raw in reader.messages(connections=conns):
                msg: Any = reader.deserialize(raw, conn.msgtype)  # a sensor_msgs/NavSatFix dataclass
                if msg.status.status < 0:
                    n_no_fix += 1
                    continue
                rows.append(navsat_fix_row(msg))
    except TrajectoryError:
        raise
    except Exception as exc:  # rosbags raises its own hierarchy for corrupt or unsupported bags
        raise TrajectoryError(f"cannot read bag: {exc}", file=path) from exc
    if not rows and n_no_fix:
        raise TrajectoryError(f"all {n_no_fix} NavSatFix messages have status < 0 (no fix) and were dropped for it, "
                              "so none remain", file=path, field="status.status",
                              expected="at least one fix with status >= 0",
                              hint="the receiver never had a fix in this recording" + ("" if topic else
                                   "; or choose another topic with --topic"))
    if not rows:
        raise TrajectoryError("no NavSatFix message with a valid fix", file=path)
    arr = np.array(sorted(rows))
    return GpsFixes(*arr.T.copy()).validate(str(path))
