"""What a system declares about itself, as plain data: the ``declaration`` of every
:class:`~harness.run.contract.Runner`.

The core reads these fields through the registry (:mod:`harness.run.systems`) and derives from them what it used to
keep in tables of its own: the image definitions the builder uses (:mod:`harness.images.build`), the log
messages a run counts, the files a system writes besides the driver output contract, and what the system accepts.
Each pinned upstream commit and checksum of a system stands in its declaration only.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from harness.calibration import DistortionModel


@dataclass(frozen=True)
class Component:
    """One upstream repository an image is built from: ``name`` is its directory under ``upstream/`` (and under
    ``--source PATH``), ``url`` and ``ref`` (a full commit) the pinned clone, ``arg`` the prefix of its build args
    ``<arg>_URL`` / ``<arg>_REF``."""

    name: str
    url: str
    ref: str
    arg: str


@dataclass(frozen=True)
class Image:
    """How a system's container image is built.

    ``components`` its pinned upstream repositories; ``needs_harness`` the image runs a python child and gets this
    harness's source; ``build_args`` the image's own build args; ``source_sha256`` the content digests
    (:func:`harness.images.build.source_digest`) of sources known to be exactly the pinned commits;
    ``folder`` the build folder (Dockerfile and the files it copies): None for ``docker/<system>/`` of this
    repository, a relative path under ``docker/``, or an absolute path (a system outside this repository)."""

    components: tuple[Component, ...] = ()
    needs_harness: bool = False
    build_args: dict[str, str] = field(default_factory=dict)
    source_sha256: tuple[str, ...] = ()
    folder: Path | None = None

    @property
    def short_ref(self) -> str:
        """The first component's commit, abbreviated to 7 characters (as prose names it); "" without components."""
        return self.components[0].ref[:7] if self.components else ""


@dataclass(frozen=True)
class LogPattern:
    """One message a system prints: ``name`` of the event, ``regex`` (multiline; its first group, if any, is
    recorded), ``kind`` 'failure' or 'info'."""

    name: str
    regex: str
    kind: Literal["failure", "info"] = "failure"


@dataclass(frozen=True)
class NativeOutputs:
    """Files a system writes in its work directory besides the driver output contract: ``keyframes`` its own
    keyframe trajectory (camera-to-world, TUM-like), ``frames`` its own per-frame trajectory, read when the
    driver's per-frame file is missing; None where it has none."""

    keyframes: str | None = None
    frames: str | None = None


@dataclass(frozen=True)
class Capabilities:
    """What a system accepts: ``pacing`` the pacing modes its parameters offer (empty for a system that reads the
    whole sequence at once), ``camera_models`` the distortion models its settings can express (any other is refused
    before the system starts; rectify such a camera first)."""

    pacing: tuple[str, ...] = ()
    camera_models: tuple[DistortionModel, ...] = (DistortionModel.none,)


@dataclass(frozen=True)
class LoopClosureOutput:
    """What a system prints when it closes a loop (regular expressions over its stdout and stderr), from its
    sources: ``closes`` False for a system without loop closure, None when its output cannot say."""

    closes: bool | None
    patterns: tuple[str, ...] = ()
    source: str = ""


@dataclass(frozen=True)
class SystemDeclaration:
    """Everything the core needs to know of a system besides its code: its ``image`` (None: no docker backend),
    the ``log_patterns`` a run counts in its output, its ``native`` output files, its ``capabilities``, what it
    prints on a ``loop_closure`` (None: not known) and its ``inputs``: the names of its parameters that hold a file
    it reads besides the sequence (each None for the system's default), given as ``--input NAME=PATH`` and an
    experiment's ``inputs: {NAME: PATH}`` (:func:`harness.run.spec.with_inputs`)."""

    image: Image | None = None
    log_patterns: tuple[LogPattern, ...] = ()
    native: NativeOutputs = NativeOutputs()
    capabilities: Capabilities = Capabilities()
    loop_closure: LoopClosureOutput | None = None
    inputs: tuple[str, ...] = ()


def match_log_patterns(patterns: Iterable[LogPattern], text: str, max_examples: int = 5
                       ) -> dict[str, dict[str, object]]:
    """Count every pattern in ``text``: ``{name: {"count", "kind", "examples", "groups"}}`` for the patterns that
    occur (examples: the first matching lines; groups: the captured values, e.g. frame numbers)."""
    events: dict[str, dict[str, object]] = {}
    for pat in patterns:
        rx = re.compile(pat.regex, re.MULTILINE)
        matches = list(rx.finditer(text))
        if not matches:
            continue
        lines = []
        for m in matches[:max_examples]:
            start = text.rfind("\n", 0, m.start()) + 1
            end = text.find("\n", m.end())
            lines.append(text[start : end if end >= 0 else len(text)].strip())
        groups = [m.group(1) for m in matches if m.groups()]
        events[pat.name] = {"count": len(matches), "kind": pat.kind, "examples": lines, "groups": groups[:1000]}
    return events
