"""The registered systems as the core sees them: the one place the core loads the registry (``runners/registry.py``),
and system names as users type them (case-insensitive, with did-you-mean suggestions). Every other core module asks
here, so the core never imports a runner module itself."""

from __future__ import annotations

from typing import TYPE_CHECKING

from harness.errors import RunnerError, closest

if TYPE_CHECKING:
    from harness.run.contract import Runner


def registry() -> dict[str, type[Runner]]:
    """Every registered system: name -> runner class, in registry order (imported on first use)."""
    from runners.registry import SYSTEMS  # noqa: TID251 - the registry's one entry point into the core

    return SYSTEMS


def system_names() -> list[str]:
    """Every registered system name, sorted."""
    return sorted(registry())


def get_runner(name: str) -> Runner:
    """An instance of the runner registered as ``name``; an unknown name raises RunnerError listing valid names."""
    cls = registry().get(name)
    if cls is None:
        raise RunnerError(f"unknown system '{name}'", field="system", expected=f"one of: {', '.join(system_names())}")
    return cls()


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
