"""Reading a Dockerfile's instructions and the build args (``ARG``) it declares.

Only what the harness checks against a system's declaration: instructions with continuation lines joined and
comments dropped, and each ``ARG NAME[=default]`` as ``NAME -> default`` (None without one)."""

from __future__ import annotations

from pathlib import Path

from harness.errors import DockerError


def dockerfile_instructions(path: Path) -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) of ``path`` in order, continuation lines joined, comments and blank lines dropped.
    A file that ends inside a continuation raises :class:`DockerError` naming it."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise DockerError(f"cannot read the Dockerfile: {exc.strerror or exc}", file=path) from None
    out: list[tuple[str, str]] = []
    buf = ""
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.endswith("\\"):
            buf += line[:-1] + " "
            continue
        buf += line
        word, _, rest = buf.partition(" ")
        out.append((word.upper(), rest.strip()))
        buf = ""
    if buf:
        raise DockerError("the Dockerfile ends inside a line continuation", file=path,
                          expected="a last instruction without a trailing backslash")  # fmt: skip
    return out


def dockerfile_args(path: Path) -> dict[str, str | None]:
    """Every build arg ``path`` declares: name -> its default (None for ``ARG NAME`` without one); the first
    declaration of a name wins (a later one in the same stage only repeats it)."""
    args: dict[str, str | None] = {}
    for word, rest in dockerfile_instructions(path):
        if word != "ARG":
            continue
        for item in rest.split():
            name, eq, default = item.partition("=")
            args.setdefault(name, default.strip('"') if eq else None)
    return args
