"""The explicit registry of systems: adding a system is one module in ``runners/`` and one entry in ``SYSTEMS``.

The core reaches this module only through :mod:`harness.run.systems`."""

from __future__ import annotations

from harness.run.contract import Runner
from runners.colmap import ColmapRunner
from runners.dso import DsoRunner
from runners.lsd_slam import LsdSlamRunner
from runners.orbslam2 import OrbSlam2Runner
from runners.orbslam3 import OrbSlam3Runner
from runners.pycolmap import PycolmapRunner
from runners.svo import SvoRunner

SYSTEMS: dict[str, type[Runner]] = {
    "orbslam3": OrbSlam3Runner,
    "pycolmap": PycolmapRunner,
    "colmap": ColmapRunner,
    "orbslam2": OrbSlam2Runner,
    "dso": DsoRunner,
    "lsd_slam": LsdSlamRunner,
    "svo": SvoRunner,
}
