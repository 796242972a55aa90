"""Benchmarking harness for monocular SLAM in forests."""

__version__ = "0.1.0"
