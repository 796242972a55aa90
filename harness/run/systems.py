"""The registered systems as the core sees them: the one place the core loads the registry (``runners/registry.py``),
and system names as users type them (case-insensitive, with did-you-mean suggestions). Every other core module asks
here, so the core never imports a runner module itself.

A system outside this repository registers through an entry point of the group :data:`ENTRY_POINT_GROUP` in its
distribution's metadata (``name = module:RunnerClass``, the name being the runner's ``name``); a bad entry is an
error naming it, never skipped."""

from __future__ import annotations

import sys
from functools import lru_cache
from typing import TYPE_CHECKING

from harness.errors import RunnerError, closest

if TYPE_CHECKING:
    from harness.run.contract import Runner
    from harness.run.declaration import SystemDeclaration

ENTRY_POINT_GROUP = "forest_slam_harness.systems"


def registry() -> dict[str, type[Runner]]:
    """Every registered system: name -> runner class, the repository's in registry order (imported on first use),
    then those of entry points."""
    from runners.registry import SYSTEMS  # noqa: TID251 - the registry's one entry point into the core

    plugins = _entry_point_systems(tuple(sys.path))
    for name in plugins:
        if name in SYSTEMS:
            raise RunnerError(f"entry point '{name}' ({ENTRY_POINT_GROUP}) names a system the harness has",
                              field="name", expected="a name not among: " + ", ".join(SYSTEMS))  # fmt: skip
    return {**SYSTEMS, **plugins}


@lru_cache(maxsize=4)
def _entry_point_systems(path: tuple[str, ...]) -> dict[str, type[Runner]]:
    """The runner classes the installed distributions register (read again when ``sys.path``, here ``path``,
    changes)."""
    from importlib.metadata import entry_points

    from harness.run.contract import Runner

    found: dict[str, type[Runner]] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        where = f"entry point '{ep.name} = {ep.value}' ({ENTRY_POINT_GROUP})"
        try:
            cls = ep.load()
        except Exception as exc:  # any failure of a third-party module is that entry's error
            raise RunnerError(f"cannot load the {where}: {type(exc).__name__}: {exc}", field="entry point") from None
        if not (isinstance(cls, type) and issubclass(cls, Runner)) or getattr(cls, "name", None) != ep.name:
            raise RunnerError(f"the {where} is not a runner class named '{ep.name}'", field="entry point",
                              expected="module:Class, a harness.run.contract.Runner subclass whose name is the "
                              "entry's")  # fmt: skip
        found[ep.name] = cls
    return found


def declaration(name: str) -> SystemDeclaration:
    """What the system registered as ``name`` declares (image, log patterns, native files, capabilities); an
    unknown name raises RunnerError listing valid names."""
    return runner_class(name).declaration


def shipped_system_names() -> list[str]:
    """The systems this repository ships (``runners/registry.py``), in registry order: every registered one but
    those of entry points."""
    plugins = _entry_point_systems(tuple(sys.path))
    return [name for name in registry() if name not in plugins]


def system_names() -> list[str]:
    """Every registered system name, sorted."""
    return sorted(registry())


def runner_class(name: str) -> type[Runner]:
    """The runner class registered as ``name``; an unknown name raises RunnerError listing valid names."""
    cls = registry().get(name)
    if cls is None:
        raise RunnerError(f"unknown system '{name}'", field="system", expected=f"one of: {', '.join(system_names())}")
    return cls


def get_runner(name: str) -> Runner:
    """An instance of the runner registered as ``name``; an unknown name raises RunnerError listing valid names."""
    return runner_class(name)()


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


def detect_log_events(system: str, text: str, max_examples: int = 5) -> dict[str, dict[str, object]]:
    """The events of the log patterns the system registered as ``system`` declares, in ``text``
    (:func:`harness.run.declaration.match_log_patterns`)."""
    from harness.run.declaration import match_log_patterns

    return match_log_patterns(declaration(system).log_patterns, text, max_examples)
