"""Backends that execute a runner's :class:`runners.base.ExecRequest`: ``local`` (child process) and ``docker``."""
