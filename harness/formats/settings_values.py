"""How numbers, words and user text are written into the files the harness writes for a system (settings, camera
and argument files): the rules the format writers (:mod:`harness.formats.opencv_yaml`,
:mod:`harness.formats.dso_camera`, :mod:`harness.formats.svo_camera`, :mod:`harness.formats.driver_args`) share.

- Numbers are refused, not coerced, when the reading system would see another value: a real that is not finite
  (OpenCV, ``atof`` and ``strtod`` read ``nan``/``inf`` differently or not at all), an integer outside the 32-bit
  range the C++ readers store it in.
- Words (a camera model, a crop mode, a key) are refused unless they are one of the words the format allows: a
  word is part of the file's structure, so there is nothing to escape it to.
- Free text that only a human reads (the calibration name in a comment line) is escaped, not refused: every
  character Python does not call printable (line breaks, including ``\\r``, NEL, U+2028 and U+2029, which YAML
  readers also end a line at; tabs; other control characters) becomes its backslash escape (``\\n``, ``\\x85``,
  ``\\u2028``) and a backslash becomes ``\\\\``, so the text stays on its line, reads unambiguously, and the run goes
  on: refusing a dataset because of its folder's name would stop a run the system could do.

Each refusal is a :class:`~harness.errors.SettingsError` naming the field and what was expected.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from harness.errors import SettingsError

INT32 = (-(2**31), 2**31 - 1)


def real_text(field: str, x: float, *, point: bool = True) -> str:
    """``x`` in the shortest digits that read back as the same double; ``point`` keeps a ``.`` or an exponent in it
    (so OpenCV's YAML parser reads a real, not an integer), else an integral value is written without ``.0``.
    A value that is not finite is refused."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise SettingsError(f"{x!r} is not a number", field=field, expected="a finite real number")
    v = float(x)
    if not math.isfinite(v):
        raise SettingsError(f"{v!r} is not finite", field=field, expected="a finite real number")
    s = repr(v)
    if point:
        return s if any(c in s for c in ".en") else s + ".0"
    return s[:-2] if s.endswith(".0") else s


def int_text(field: str, n: int | float, lo: int = INT32[0], hi: int = INT32[1]) -> str:
    """The integer ``n`` (a bool is 0 or 1) in decimal; refused outside ``lo..hi`` (default: 32-bit signed, what the
    systems' C++ readers store an integer in)."""
    if isinstance(n, float) and n.is_integer():
        n = int(n)
    if not isinstance(n, int):
        raise SettingsError(f"{n!r} is not an integer", field=field, expected=f"an integer in {lo}..{hi}")
    if not lo <= int(n) <= hi:
        raise SettingsError(f"{int(n)} is out of range", field=field, expected=f"an integer in {lo}..{hi}")
    return str(int(n))


def word_text(field: str, word: str, allowed: Iterable[str]) -> str:
    """``word`` when it is one of ``allowed`` (a structural word of the format), else refused naming them."""
    choices = tuple(allowed)
    if word not in choices:
        raise SettingsError(f"{word!r} is not a word this file can hold", field=field, expected=" or ".join(choices))
    return word


def escape_text(text: str) -> str:
    """``text`` with a backslash doubled and every non-printable character (line breaks, tabs, other control and
    format characters) replaced by its Python backslash escape: one line, readable, and unambiguous."""
    out = []
    for c in text:
        if c == "\\":
            out.append("\\\\")
        elif c.isprintable():
            out.append(c)
        else:
            code = ord(c)
            out.append({"\n": "\\n", "\r": "\\r", "\t": "\\t"}.get(c) or (
                f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"))
    return "".join(out)
