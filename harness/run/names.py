"""System names as users type them: case-insensitive, with did-you-mean suggestions for unknown ones."""

from __future__ import annotations

from harness.errors import RunnerError, closest


def system_names() -> list[str]:
    """Every registered system name, sorted."""
    from runners.registry import SYSTEMS

    return sorted(SYSTEMS)


def normalise_system(name: str) -> str:
    """The registered spelling of ``name`` when it differs only in case (or surrounding blanks), else ``name``."""
    names = system_names()
    if name in names:
        return name
    by_lower = {n.lower(): n for n in names}
    return by_lower.get(name.strip().lower(), name)


def canonical_system(name: str, field: str = "system") -> str:
    """The registered system called ``name`` (any case); an unknown name raises :class:`RunnerError` with the
    closest names and the valid ones."""
    resolved = normalise_system(str(name))
    names = system_names()
    if resolved in names:
        return resolved
    near = closest(str(name), names)
    raise RunnerError(f"unknown system '{name}'", field=field, expected="one of: " + ", ".join(names),
                      hint=near or None)  # fmt: skip
