"""Trajectory toolkit: pure math (trajectory, sync, align, metrics) below, file I/O and GPS beside it."""
