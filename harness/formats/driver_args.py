"""The command lines the runners write for a system's process: the classic C++ drivers' ``key=value`` arguments
(docker/common/harness_driver.h ``Options``: split at the first ``=``, the last of a repeated key kept) and the
python children's ``--name=value`` options (argparse), and the JSON options file the COLMAP children read
(:func:`write_options_json`: JSON escapes every string, so only a non-finite number is refused).

A command line is a list handed to ``execve`` (the local backend) or to the Docker API (the docker backend), never
to a shell, so a value reaches the system byte for byte: paths and words are written as they are, not escaped,
quotes and newlines included. What cannot be represented is refused (a
:class:`~harness.errors.SettingsError` naming the option): a NUL character (it ends a C string), a key that is
not an identifier, a number that is not finite. A python child's option is written as one
``--name=value`` word so that a value starting with ``-`` is not read as another option.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from pathlib import Path

from harness.errors import SettingsError
from harness.formats.settings_values import int_text, real_text

#: a value of a command-line option: a bool is written 1/0, a real in its shortest round-trip digits
ArgValue = str | Path | int | float | bool
KEY = re.compile(r"[a-z][a-z0-9_]*")
LONG = re.compile(r"[a-z][a-z0-9-]*")


def arg_text(field: str, value: ArgValue) -> str:
    """One option's value as the system reads it back (``3.0`` as ``3``); NUL and non-finite reals refused."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return int_text(field, value, -(2**63), 2**63 - 1)
    if isinstance(value, float):
        return real_text(field, value, point=False)
    text = str(value)
    if "\0" in text:
        raise SettingsError(f"{text!r} holds a NUL character, which a command line cannot pass", field=field,
                            expected="a value without NUL")  # fmt: skip
    return text


def key_value_args(options: Mapping[str, ArgValue]) -> list[str]:
    """``key=value`` words in the order given (keys: lower-case identifiers)."""
    return _option_words(options, KEY, "a lower-case identifier", "{}={}")


def long_option_args(options: Mapping[str, ArgValue]) -> list[str]:
    """``--name=value`` words in the order given (names: lower-case words joined by ``-``)."""
    return _option_words(options, LONG, "lower-case words and -", "--{}={}")


def _option_words(options: Mapping[str, ArgValue], name: re.Pattern[str], expected: str, form: str) -> list[str]:
    """One word ``form.format(name, value)`` per option, in the order given; a name ``name`` does not match fully
    is refused."""
    out = []
    for key, value in options.items():
        if not name.fullmatch(key):
            raise SettingsError(f"{key!r} is not an option name", field=key, expected=expected)
        out.append(form.format(key, arg_text(key, value)))
    return out


def parse_key_value_args(argv: list[str]) -> dict[str, str]:
    """The options of a driver's command line as harness_driver.h's ``Options`` reads them (first ``=`` splits,
    the last of a repeated key wins); a word that is not ``key=value`` is refused."""
    out: dict[str, str] = {}
    for word in argv:
        key, eq, value = word.partition("=")
        if not eq or not key:
            raise SettingsError(f"argument {word!r} is not key=value", field="argv", expected="key=value")
        out[key] = value
    return out


def write_options_json(path: Path, options: Mapping[str, object]) -> Path:
    """An options file a python child reads with ``json.loads``: JSON escapes every string; a real that is not
    finite (which JSON cannot hold) is refused."""
    for key, value in options.items():
        for v in value if isinstance(value, list | tuple) else [value]:
            if isinstance(v, float) and not math.isfinite(v):
                raise SettingsError(f"{v!r} is not finite", file=path, field=key, expected="a finite real number")
    path.write_text(json.dumps(options, indent=2, allow_nan=False) + "\n")
    return path
