"""The explicit registry of systems: adding a system is one module in ``runners/`` and one line here."""

from __future__ import annotations

from harness.errors import RunnerError
from runners.base import Runner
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
    # container systems (issue 7) add one line each below, e.g. "orbslam2": OrbSlam2Runner,
    "orbslam2": OrbSlam2Runner,
    "dso": DsoRunner,
    "lsd_slam": LsdSlamRunner,
    "svo": SvoRunner,
}


def get_runner(name: str) -> Runner:
    """An instance of the runner registered as ``name``; an unknown name raises RunnerError listing valid names."""
    try:
        cls = SYSTEMS[name]
    except KeyError:
        raise RunnerError(
            f"unknown system '{name}'", field="system", expected=f"one of: {', '.join(sorted(SYSTEMS))}"
        ) from None
    return cls()
