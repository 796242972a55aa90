"""What the systems' image declarations say beyond one build: the list of images CI builds, and whether each
Dockerfile's pinned defaults agree with its declaration.

The declaration (:class:`~harness.run.declaration.Image`) is the one source of a system's pins: the builder passes
them as build args (:func:`harness.images.build._build_args`). A Dockerfile may repeat a pin as an
``ARG`` default (so that a plain ``docker build`` of the folder clones the same commit, and so that the engine's
layer cache of existing images stays valid); :func:`pin_mismatches` is the check that such a default never
drifts from the declaration."""

from __future__ import annotations

from dataclasses import dataclass

from harness.formats.dockerfile import dockerfile_args
from harness.images.build import ImageSpec, image_specs


@dataclass(frozen=True)
class ImageBuild:
    """One image CI builds: ``system`` and, for an image built from pinned upstream sources, ``source_archive``
    (the file name of the archive of those sources, ``<system>.tar.gz``, given to ``harness build --source``);
    None for an image of packages only."""

    system: str
    source_archive: str | None


def build_plan() -> list[ImageBuild]:
    """Every registered system's image, those built from pinned upstream sources first (they share the toolchain
    layer, built once by the first), each group in registry order."""
    specs = list(image_specs().values())
    pinned = [ImageBuild(s.system, f"{s.system}.tar.gz") for s in specs if s.components]
    return pinned + [ImageBuild(s.system, None) for s in specs if not s.components]


def pin_mismatches(spec: ImageSpec) -> list[str]:
    """Where ``spec``'s Dockerfile disagrees with its declaration, one line each naming the file, the ``ARG`` and
    what the declaration says (empty when they agree): every component's ``<arg>_URL`` and ``<arg>_REF`` must be
    declared, with no default or the declared one; a default of one of the image's own build args, of
    ``HARNESS_SYSTEM`` and (for an image of upstream sources) of ``HARNESS_UPSTREAM_REF`` must be the declared
    value."""
    path = spec.context_dir / "Dockerfile"
    declared = dockerfile_args(path)
    expected: dict[str, str] = {}
    for comp in spec.components:
        expected.update({f"{comp.arg}_URL": comp.url, f"{comp.arg}_REF": comp.ref})
    required = list(expected)
    expected.update({**spec.build_args, "HARNESS_SYSTEM": spec.system})
    if spec.components:
        expected["HARNESS_UPSTREAM_REF"] = spec.upstream_ref
    out = [f"{path}: ARG {name} missing, the declaration pins {expected[name]}" for name in required
           if name not in declared]  # fmt: skip
    for name, value in expected.items():
        default = declared.get(name)
        if default is not None and default != value:
            out.append(f"{path}: ARG {name}={default}, the declaration pins {value}")
    return out
