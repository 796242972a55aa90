"""Running systems: specs, execution, run directories, scoring, the SQLite results store and Rerun recordings.

The library API is :mod:`harness.run.api` (``RunSpec``, ``InputOptions``, ``execute_run``, ``RunRecord``). This
package's ``__init__`` imports nothing: the adapters and backends import :mod:`harness.run.contract`, which runs it,
and the API sits above them.
"""
