"""The systems table of the docs, generated from the registry: each system's backends (its default first), what it
is (its runner's ``description``) and the upstream its image is pinned to (its declaration's components, or its
image's own build args). The README holds a copy of the table for the systems this repository ships, which a test
compares with :func:`systems_markdown`; ``harness systems --markdown`` prints it."""

from __future__ import annotations

from collections.abc import Iterable

from harness.run.declaration import Image
from harness.run.systems import registry, shipped_system_names

HEADER = ("system", "backends", "what", "pinned upstream")


def image_pins(image: Image | None) -> str:
    """The upstream an image is built from, as the table writes it: each component's name and abbreviated commit
    (``dso 7b0c99f``), else the image's own build args (``PYORBSLAM3_VERSION=0.1.1``); "-" without an image or
    either."""
    if image is None:
        return "-"
    if image.components:
        return " + ".join(f"{c.name} {c.ref[:7]}" for c in image.components)
    return ", ".join(f"{k}={v}" for k, v in image.build_args.items()) or "-"


def systems_markdown(names: Iterable[str] | None = None) -> str:
    """The markdown table of the systems ``names`` (default: those this repository ships), in registry order, one
    row each, ending with a newline."""
    systems = registry()
    chosen = list(names) if names is not None else shipped_system_names()
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    for name in (n for n in systems if n in chosen):
        cls = systems[name]
        cells = [f"`{name}`", ", ".join(cls.backends), getattr(cls, "description", "") or "-",
                 image_pins(cls.declaration.image)]  # fmt: skip
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"
