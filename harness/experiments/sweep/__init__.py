"""Sweeps: an experiment's planned runs executed (in parallel, resumable) into a sweep directory and read back.

:mod:`.run` executes the plan, :mod:`.checks` refuses a plan that cannot run before anything starts,
:mod:`.sweepdir` is the sweep directory (plan, store, finished runs).
"""
