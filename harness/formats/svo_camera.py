"""SVO 1.0's camera file as our driver reads it (docker/svo/driver.cpp ``load_camera``): ``key: value`` lines, the
key before the first ``:``, the value after it with leading blanks dropped, a line starting with ``#`` skipped,
the last of a repeated key kept; ``cam_model`` is ``Pinhole`` or ``ATAN``, every other value a number (``atof``).

The writer (:func:`svo_camera_text`) writes only the format's keys, its two model words and numbers, so nothing is
escaped: anything else is refused (:mod:`harness.formats.settings_values`); the calibration's name is not written.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from harness.errors import SettingsError
from harness.formats.settings_values import int_text, real_text, word_text

MODELS = ("Pinhole", "ATAN")
#: the number keys the driver reads, in the order written (cam_d0..d3: Pinhole k1 k2 p1 p2, ATAN d0 = omega)
KEYS = ("cam_fx", "cam_fy", "cam_cx", "cam_cy", "cam_d0", "cam_d1", "cam_d2", "cam_d3")


def svo_camera_text(model: str, size: tuple[int, int], values: Mapping[str, float]) -> str:
    """``cam_model``, ``cam_width``/``cam_height`` (pixels) and ``values`` by key (each one of :data:`KEYS`, a
    finite real); anything else is a :class:`~harness.errors.SettingsError` naming the key."""
    lines = [f"cam_model: {word_text('cam_model', model, MODELS)}"]
    lines += [f"cam_{n}: {int_text(f'cam_{n}', v, 1)}" for n, v in zip(("width", "height"), size)]
    for key, v in values.items():
        if key not in KEYS:
            raise SettingsError(f"{key!r} is not an SVO camera key", field=key, expected=", ".join(KEYS))
        lines.append(f"{key}: {real_text(key, v)}")
    return "\n".join(lines) + "\n"


def read_svo_camera(path: Path) -> dict[str, str]:
    """The ``key: value`` pairs of an SVO camera file, parsed as the driver parses them (values as text)."""
    out: dict[str, str] = {}
    for line in Path(path).read_bytes().decode().split("\n"):  # getline: only "\n" ends a line
        if ":" not in line or line.startswith("#"):
            continue
        key, value = line.split(":", 1)
        out[key] = value.lstrip(" \t")
    return out
