"""The one YAML reader: ``yaml.safe_load`` that refuses a key given twice in a mapping (PyYAML keeps the last one
silently, so a calibration or an experiment listing ``fx`` twice would be read with whichever came last), block or
flow style alike (a JSON file is read as YAML: ``{"a": 1, "a": 2}`` is refused too), and an integer too long for
Python to convert (more than ``sys.get_int_max_str_digits()`` digits) as an error naming its key and line, not a
``ValueError``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, ScalarNode

from harness.errors import ConfigError, HarnessError


class DuplicateKeyError(yaml.constructor.ConstructorError):
    """A mapping gives one key twice (``key``, at ``problem_mark``)."""

    def __init__(self, key: object, first_line: int, node: yaml.Node) -> None:
        super().__init__(None, None, f"key '{key}' is given twice (first at line {first_line})", node.start_mark)
        self.key = key


INT_TAG = "tag:yaml.org,2002:int"


class NumberTooLongError(yaml.constructor.ConstructorError):
    """An integer with more digits than Python converts (``key`` the mapping key it is the value of, or None)."""

    def __init__(self, n_digits: int, node: yaml.Node, key: object = None) -> None:
        limit = sys.get_int_max_str_digits()
        super().__init__(None, None, f"an integer of {n_digits} digits is too long (at most {limit} digits)",
                         node.start_mark)  # fmt: skip
        self.key = key


def _too_long(node: yaml.Node) -> int | None:
    """The digit count of an integer scalar too long to convert, else None."""
    if not isinstance(node, ScalarNode) or node.tag != INT_TAG:
        return None
    n_digits = len(str(node.value).lstrip("+-").replace("_", ""))  # a hex or octal prefix counts: it is close
    limit = sys.get_int_max_str_digits()
    return n_digits if limit and n_digits > limit else None


class UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` whose mappings refuse a repeated key (merge keys ``<<`` are left to PyYAML), except the
    keys in ``may_repeat`` (a published file's known quirk that its reader never uses)."""

    may_repeat: frozenset[Any] = frozenset()

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, value_node in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            n_digits = _too_long(value_node)
            if n_digits is not None:
                raise NumberTooLongError(n_digits, value_node, key)
            try:
                if key in seen and key not in self.may_repeat:
                    raise DuplicateKeyError(key, seen[key], key_node)
                seen[key] = key_node.start_mark.line + 1
            except TypeError:  # an unhashable key: PyYAML's own construct_mapping reports it
                continue
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: ScalarNode) -> int:
        """PyYAML's integer, refusing one too long to convert (a list item; a mapping value is caught above)."""
        n_digits = _too_long(node)
        if n_digits is not None:
            raise NumberTooLongError(n_digits, node)
        return int(super().construct_yaml_int(node))


UniqueKeyLoader.add_constructor(INT_TAG, UniqueKeyLoader.construct_yaml_int)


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
    if isinstance(exc, (DuplicateKeyError, NumberTooLongError)):
        return f"{problem} (line {mark.line + 1})" if mark is not None else str(problem)
    return f"not valid YAML{where}: {problem}"


def yaml_error_key(exc: yaml.YAMLError) -> str | None:
    """The mapping key a duplicate-key or too-long-number error is about (None for other errors or a list item)."""
    key = getattr(exc, "key", None) if isinstance(exc, (DuplicateKeyError, NumberTooLongError)) else None
    return str(key) if key is not None else None


def load_yaml_text(text: str, source: str | Path | None, error: type[HarnessError] = ConfigError,
                   may_repeat: frozenset[str] = frozenset()) -> Any:  # fmt: skip
    """:func:`load_yaml`, with a bad document raised as ``error`` naming ``source`` and the line."""
    try:
        return load_yaml(text, may_repeat)
    except yaml.YAMLError as exc:
        raise error(yaml_problem(exc), file=source, field=yaml_error_key(exc)) from None
