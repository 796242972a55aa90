"""Running systems: specs, execution, run directories, scoring, the SQLite results store and Rerun recordings."""

from harness.run.api import InputOptions, RunRecord, RunSpec, execute_run

__all__ = ["InputOptions", "RunRecord", "RunSpec", "execute_run"]
