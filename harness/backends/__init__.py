"""Backends that execute a runner's :class:`harness.run.contract.ExecRequest`: ``local`` (child process) and
``docker`` (container)."""
