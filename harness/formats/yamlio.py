"""The one YAML reader: ``yaml.safe_load`` that refuses a key given twice in a mapping (PyYAML keeps the last one
silently, so a calibration or an experiment listing ``fx`` twice would be read with whichever came last)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode

from harness.errors import ConfigError, HarnessError


class DuplicateKeyError(yaml.constructor.ConstructorError):
    """A mapping gives one key twice (``key``, at ``problem_mark``)."""

    def __init__(self, key: object, first_line: int, node: yaml.Node) -> None:
        super().__init__(None, None, f"key '{key}' is given twice (first at line {first_line})", node.start_mark)
        self.key = key


class UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` whose mappings refuse a repeated key (merge keys ``<<`` are left to PyYAML), except the
    keys in ``may_repeat`` (a published file's known quirk that its reader never uses)."""

    may_repeat: frozenset[Any] = frozenset()

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.setdefault(key, key_node.start_mark.line + 1)
            except TypeError:  # an unhashable key: PyYAML's own construct_mapping reports it
                continue
            if first != key_node.start_mark.line + 1 and key not in self.may_repeat:
                raise DuplicateKeyError(key, first, key_node)
        return super().construct_mapping(node, deep=deep)


def load_yaml(text: str, may_repeat: frozenset[str] = frozenset()) -> Any:
    """``yaml.safe_load`` of ``text`` refusing duplicate keys other than ``may_repeat`` (raises ``yaml.YAMLError``)."""
    if not may_repeat:
        return yaml.load(text, Loader=UniqueKeyLoader)
    loader = type("TolerantLoader", (UniqueKeyLoader,), {"may_repeat": frozenset(may_repeat)})
    return yaml.load(text, Loader=loader)


def yaml_problem(exc: yaml.YAMLError) -> str:
    """``not valid YAML at line L, column C: problem`` (or the key given twice) for a PyYAML error."""
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    if isinstance(exc, DuplicateKeyError):
        return f"{problem} (line {mark.line + 1})" if mark is not None else str(problem)
    return f"not valid YAML{where}: {problem}"


def load_yaml_text(text: str, source: str | Path | None, error: type[HarnessError] = ConfigError,
                   may_repeat: frozenset[str] = frozenset()) -> Any:  # fmt: skip
    """:func:`load_yaml`, with a bad document raised as ``error`` naming ``source`` and the line."""
    try:
        return load_yaml(text, may_repeat)
    except yaml.YAMLError as exc:
        field = str(exc.key) if isinstance(exc, DuplicateKeyError) else None
        raise error(yaml_problem(exc), file=source, field=field) from None
