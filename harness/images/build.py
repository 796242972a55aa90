"""Building the system images under ``docker/<system>/`` through the docker SDK.

The build context is assembled in memory: the files of ``docker/<system>/``, ``common/`` (the drivers' shared C++
I/O header, ``docker/common/``), ``harness-src/`` (this harness package and its ``requirements.txt``, for the
images that run a python child) ``host-ca/`` (extra CA certificates of this site, see :func:`build_ca_certificates`) and
``upstream/<component>/`` (a local source checkout given with ``--source``;
empty otherwise, and the Dockerfile then clones the pinned commit). Builds use ``network_mode="host"`` (apt, PyPI,
git); with ``--source`` the classic images need nothing from the network but Debian packages.
"""

from __future__ import annotations

import io
import logging
import subprocess
import tarfile
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from harness import __version__
from harness.docker_engine import LABEL_REF, LABEL_SYSTEM, LABEL_VERSION, client
from harness.errors import DockerError
from harness.run.declaration import Component as Component  # one definition, in the systems' declarations

log = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parents[2]
DOCKER_DIR = REPO_ROOT / "docker"
_EXCLUDE_PARTS = {"__pycache__", ".git", ".pytest_cache", ".mypy_cache", "build", "runs"}


@dataclass(frozen=True)
class ImageSpec:
    """One image, as the builder uses it: a system's declared :class:`~harness.run.declaration.Image` with the
    system's name. ``source_sha256`` the :func:`source_digest` of sources known to be exactly the pinned commits
    (the shipped archive of one ``git archive`` folder per component), so that a build from that content, as the
    archive anywhere or as its extracted tree, is recorded as matching the pinned refs; ``folder`` the build folder
    (None: ``docker/<system>/``; relative: under ``docker/``)."""

    system: str
    components: tuple[Component, ...] = ()
    needs_harness: bool = False
    build_args: dict[str, str] = field(default_factory=dict)
    note: str = ""
    source_sha256: tuple[str, ...] = ()
    folder: Path | None = None

    @property
    def upstream_ref(self) -> str:
        if not self.components:
            return ",".join(f"{k}={v}" for k, v in self.build_args.items()) or "debian"
        return ",".join(f"{c.name}@{c.ref[:12]}" for c in self.components)

    @property
    def context_dir(self) -> Path:
        """The folder holding the Dockerfile and the files it copies."""
        return DOCKER_DIR / (self.folder if self.folder is not None else self.system)


def image_specs() -> dict[str, ImageSpec]:
    """The image of every registered system that declares one (registry order), from its runner's declaration."""
    from harness.run.systems import registry

    specs = {}
    for name, cls in registry().items():
        image = cls.declaration.image
        if image is not None:
            specs[name] = ImageSpec(name, image.components, image.needs_harness, dict(image.build_args),
                                    source_sha256=image.source_sha256, folder=image.folder)  # fmt: skip
    return specs


# The portable instruction-set baseline of the classic images, per host architecture (never -march=native).
MARCH_BY_MACHINE = {"x86_64": "x86-64-v2", "amd64": "x86-64-v2", "aarch64": "armv8-a", "arm64": "armv8-a"}


def portable_march(machine: str | None = None) -> str:
    """The ``-march`` baseline for images built on ``machine`` (default: this host, ``platform.machine()``)."""
    import platform

    machine = (machine or platform.machine()).lower()
    try:
        return MARCH_BY_MACHINE[machine]
    except KeyError:
        raise DockerError(
            f"no portable -march baseline known for the architecture '{machine}'",
            field="HARNESS_MARCH",
            expected=", ".join(sorted(MARCH_BY_MACHINE)),
            hint="`harness build` has no option for it: from Python, build_image(SYSTEM, build_args={'HARNESS_MARCH': "
                 "'<value>'}) for this architecture",
        ) from None


def image_spec(system: str) -> ImageSpec:
    """The image of the registered system ``system``; a system without one raises DockerError naming those with."""
    specs = image_specs()
    try:
        return specs[system]
    except KeyError:
        raise DockerError(
            f"no image definition for system '{system}'", field="system", expected=", ".join(sorted(specs))
        ) from None


def default_tag(system: str) -> str:
    """The image tag the system's runner expects (``Runner.docker_image``), else ``forest-slam/<system>:<version>``."""
    try:
        from harness.run.systems import registry

        tag = getattr(registry().get(system), "docker_image", None)
    except Exception:  # the registry may fail to import while another system is broken
        tag = None
    return tag or f"forest-slam/{system}:{__version__}"


def harness_requirements(pyproject: Path = REPO_ROOT / "pyproject.toml") -> list[str]:
    """The harness's runtime dependencies from pyproject.toml (installed in the images that run python)."""
    data = tomllib.loads(pyproject.read_text())
    return list(data["project"]["dependencies"])


def host_constraints() -> list[str]:
    """``name==version`` for every distribution installed in this environment (public releases only), used as
    pip constraints in the images so that their python packages match the local backend's."""
    from importlib.metadata import distributions

    pins = {}
    for dist in distributions():
        name, version = dist.metadata["Name"], dist.version
        if not name or "+" in version or name.lower().replace("_", "-") == "forest-slam-harness":
            continue
        pins[name.lower()] = f"{name}=={version}"
    return [pins[k] for k in sorted(pins)]


def normal_mode(info: tarfile.TarInfo) -> int:
    """The mode a context entry gets, whatever tree it came from: 0o755 for directories and executables, 0o644 for
    other files (symbolic links keep theirs). The engine's build cache keys on modes, and the same sources come
    with 0o664 from root's ``tar -x`` of the shipped archives, 0o644 from an unpack here or a git checkout."""
    if info.isdir():
        return 0o755
    if info.isreg():
        return 0o755 if info.mode & 0o111 else 0o644
    return info.mode


def _add_tree(tar: tarfile.TarFile, src: Path, arcname: str) -> None:
    def _filter(info: tarfile.TarInfo) -> tarfile.TarInfo | None:
        if any(part in _EXCLUDE_PARTS for part in Path(info.name).parts[1:]):
            return None
        info.uid = info.gid = 0
        info.uname = info.gname = "root"
        info.mode = normal_mode(info)
        return info

    tar.add(str(src), arcname=arcname, filter=_filter)


def _add_bytes(tar: tarfile.TarFile, name: str, data: bytes, mode: int = 0o644) -> None:
    info = tarfile.TarInfo(name)
    info.size, info.mode, info.mtime = len(data), mode, 0
    tar.addfile(info, io.BytesIO(data))


def _add_dir(tar: tarfile.TarFile, name: str) -> None:
    info = tarfile.TarInfo(name)
    info.type, info.mode, info.mtime = tarfile.DIRTYPE, 0o755, 0
    tar.addfile(info)


def component_dirs(spec: ImageSpec, source: Path) -> dict[str, Path]:
    """Map each component to its checkout under ``source``: ``source/<name>`` (case-insensitive), or ``source``
    itself for a single-component system. Raises :class:`DockerError` naming what is missing."""
    source = Path(source).resolve()
    if not source.is_dir():
        raise DockerError("source directory not found", file=source, field="--source")
    children = {p.name.lower(): p for p in source.iterdir() if p.is_dir()}
    found: dict[str, Path] = {}
    for comp in spec.components:
        sub = children.get(comp.name.lower())
        if sub is not None:
            found[comp.name] = sub
        elif len(spec.components) == 1 and (source / "CMakeLists.txt").is_file():
            found[comp.name] = source
        else:
            names = ", ".join(c.name for c in spec.components)
            raise DockerError(
                f"no checkout of {comp.name} found",
                file=source,
                field="--source",
                expected=f"a directory holding {names} checkouts"
                + (" (or the checkout itself)" if len(spec.components) == 1 else ""),
            )
    return found


def build_ca_certificates() -> list[Path]:
    """Extra CA certificates the build trusts (a site's TLS-intercepting proxy): ``*.crt`` in
    ``$HARNESS_BUILD_CA_DIR`` or ``/usr/local/share/ca-certificates``, copied into the images' trust store."""
    import os

    root = Path(os.environ.get("HARNESS_BUILD_CA_DIR", "/usr/local/share/ca-certificates"))
    return sorted(p for p in root.glob("*.crt") if p.is_file()) if root.is_dir() else []


def git_head(path: Path) -> str | None:
    """The commit checked out in ``path`` when ``path`` is the top of its own git checkout (not a folder inside
    some other repository), else None."""
    try:
        out = subprocess.run(["git", "-C", str(path), "rev-parse", "--show-toplevel", "HEAD"], capture_output=True,
                             text=True, timeout=10)  # fmt: skip
    except (OSError, subprocess.TimeoutExpired):
        return None
    lines = out.stdout.split()
    if out.returncode != 0 or len(lines) != 2 or Path(lines[0]).resolve() != Path(path).resolve():
        return None
    return lines[1]


ARCHIVE_SUFFIXES = (".tar.gz", ".tgz", ".tar", ".tar.xz", ".tar.bz2")


def is_archive(path: Path) -> bool:
    return path.is_file() and path.name.lower().endswith(ARCHIVE_SUFFIXES)


def source_digest(context: bytes) -> str:
    """sha256 of the upstream sources in a gzipped build context: every entry under ``upstream/`` (path, type,
    mode, link target, content) in path order. It depends on the content only: an archive anywhere and its
    extracted tree give one digest (modes are normalised when the context is made, :func:`normal_mode`)."""
    import hashlib

    h = hashlib.sha256()
    with tarfile.open(fileobj=io.BytesIO(context)) as tar:
        members = sorted((m for m in tar.getmembers() if m.name.startswith("upstream/")), key=lambda m: m.name)
        for m in members:
            h.update(f"{m.name}\0{m.type.decode()}\0{m.mode:o}\0{m.linkname}\0{m.size}\0".encode())
            data = tar.extractfile(m) if m.isreg() else None
            if data is not None:
                h.update(data.read())
    return h.hexdigest()


def unpack_archive(archive: Path, dest: Path) -> Path:
    """Unpack a source archive into ``dest`` (members outside it refused) and return the folder holding the
    component folders: ``dest`` itself, or its single top-level folder when the archive wraps everything in one."""
    try:
        with tarfile.open(archive) as tar:
            tar.extractall(dest, filter="data")
    except (tarfile.TarError, OSError, EOFError) as exc:
        raise DockerError(f"cannot unpack the source archive: {exc}", file=archive, field="--source",
                          expected="a .tar/.tar.gz/.tgz archive of the upstream checkout(s)") from None  # fmt: skip
    entries = [p for p in dest.iterdir() if not p.name.startswith(".")]
    return entries[0] if len(entries) == 1 and entries[0].is_dir() and not (dest / "CMakeLists.txt").exists() \
        and not (entries[0] / "CMakeLists.txt").exists() else dest  # fmt: skip


PINNED_SOURCE = "local-archive:pinned"


def source_provenance(spec: ImageSpec, dirs: dict[str, Path] | None, digest: str) -> str:
    """How local sources relate to the pinned refs, for the image's source label. Checkouts with git metadata
    (``dirs``, each the top of its own checkout): ``local-git:pinned`` (every HEAD is its pinned commit) or
    ``local-git:differs(...)`` naming the components whose HEAD is not. Otherwise by content (``digest``,
    :func:`source_digest`): ``local-archive:pinned`` when it is the content of the shipped archive of the pinned
    commits (that archive at any path, or its extracted tree), else ``local:unverified(content=<digest>)``. The
    label is a build arg of every build step, so it depends on the sources' content, never on their path or form:
    the same sources hit the engine's cache."""
    heads = {c.name: git_head(dirs[c.name]) for c in spec.components} if dirs is not None else {}
    if heads and all(h is not None for h in heads.values()):
        differs = [f"{c.name}@{heads[c.name][:12]}" for c in spec.components if heads[c.name] != c.ref]  # type: ignore[index]
        return "local-git:pinned" if not differs else f"local-git:differs({','.join(differs)})"
    return PINNED_SOURCE if digest in spec.source_sha256 else f"local:unverified(content={digest[:16]})"


def build_context(system: str, source: Path | None = None) -> tuple[bytes, dict[str, str]]:
    """The gzipped build context of ``system`` and the resolved upstream refs (component -> ref).

    ``source``: a folder of component checkouts (or the checkout itself for a one-component system), or an archive
    of them (``.tar.gz`` as shipped with the pinned sources). The refs map also holds ``"source"``: the provenance
    of the local tree (:func:`source_provenance`)."""
    if source is not None and is_archive(Path(source)):
        import tempfile

        with tempfile.TemporaryDirectory(prefix="harness-src-") as tmp:
            tree = unpack_archive(Path(source), Path(tmp))
            ctx, refs, _dirs = _context(system, tree)
            refs["source"] = source_provenance(image_spec(system), None, source_digest(ctx))
            return ctx, refs
    ctx, refs, dirs = _context(system, source)
    if source is not None:
        refs["source"] = source_provenance(image_spec(system), dirs, source_digest(ctx))
    return ctx, refs


def _context(system: str, source: Path | None) -> tuple[bytes, dict[str, str], dict[str, Path]]:
    """The gzipped build context, the pinned refs and the component folders found under ``source``."""
    spec = image_spec(system)
    sysdir = spec.context_dir
    if not (sysdir / "Dockerfile").is_file():
        raise DockerError("Dockerfile not found", file=sysdir / "Dockerfile")
    refs = {c.name: c.ref for c in spec.components}
    dirs: dict[str, Path] = {}
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz", compresslevel=1) as tar:
        for entry in sorted(sysdir.iterdir()):
            _add_tree(tar, entry, entry.name)
        if (DOCKER_DIR / "common").is_dir():
            _add_tree(tar, DOCKER_DIR / "common", "common")
        if spec.needs_harness:
            _add_dir(tar, "harness-src")
            for name in ("harness", "runners"):
                _add_tree(tar, REPO_ROOT / name, f"harness-src/{name}")
            _add_tree(tar, REPO_ROOT / "pyproject.toml", "harness-src/pyproject.toml")
            readme = REPO_ROOT / "README.md"
            _add_bytes(tar, "harness-src/README.md", readme.read_bytes() if readme.is_file() else b"harness\n")
            _add_bytes(tar, "harness-src/requirements.txt", ("\n".join(harness_requirements()) + "\n").encode())
            _add_bytes(tar, "harness-src/constraints.txt", ("\n".join(host_constraints()) + "\n").encode())
        _add_dir(tar, "host-ca")
        for crt in build_ca_certificates():
            _add_bytes(tar, f"host-ca/{crt.name}", crt.read_bytes())
        _add_dir(tar, "upstream")
        if source is not None:
            if not spec.components:
                raise DockerError(f"system '{system}' is not built from upstream sources", field="--source")
            dirs = component_dirs(spec, source)
            for name, path in dirs.items():
                _add_tree(tar, path, f"upstream/{name}")
    return buf.getvalue(), refs, dirs


@dataclass
class BuildResult:
    system: str
    tag: str
    image_id: str
    seconds: float
    labels: dict[str, str]


def build_image(
    system: str,
    source: Path | None = None,
    tag: str | None = None,
    on_log: Callable[[str], None] | None = None,
    nocache: bool = False,
    build_args: dict[str, str] | None = None,
) -> BuildResult:
    """Build ``docker/<system>`` as ``tag`` (default :func:`default_tag`), streaming each log line to ``on_log``.

    The image is labelled with the system, the upstream ref(s) and the harness version. Raises
    :class:`DockerError` with the failing step's last lines when the build fails."""
    spec = image_spec(system)
    tag = tag or default_tag(system)
    context, refs = build_context(system, source)
    args = _build_args(system, spec, refs.pop("source", None), build_args)
    try:
        previous = client().images.get(tag).id
    except Exception:  # not built yet
        previous = None
    start = time.monotonic()
    log.info("building %s (%d kB context)", tag, len(context) // 1024)
    image_id = _stream_build(system, tag, context, args, nocache, on_log)
    img = client().images.get(tag)
    if previous and previous != img.id:  # the replaced image would linger untagged (a full copy on vfs)
        try:
            client().images.remove(previous, noprune=False)
        except Exception as exc:  # still used by a container, or shares layers: leave it
            log.debug("keeping previous image %s: %s", previous[:19], exc)
    labels = dict(img.labels or {})
    if labels.get(LABEL_SYSTEM) != system or labels.get(LABEL_VERSION) != __version__:
        raise DockerError(
            f"built {tag} lacks the harness labels (got {labels})",
            file=spec.context_dir / "Dockerfile",
            expected="ARG HARNESS_SYSTEM/HARNESS_UPSTREAM_REF/HARNESS_VERSION/HARNESS_SOURCE and a LABEL using them",
        )
    return BuildResult(system, tag, image_id or img.id, time.monotonic() - start, labels)


def _build_args(system: str, spec: ImageSpec, provenance: str | None, extra: dict[str, str] | None) -> dict[str, str]:
    """The build args: the image's own, the pinned component URLs/refs, the portable -march, and the label values
    (the pinned refs always; where the sources came from, and whether they matched the pin, in the source label).
    Labels go through build args consumed by the Dockerfile's LABEL (one layer, not one per label)."""
    args = {**spec.build_args, **(extra or {})}
    for comp in spec.components:
        args.setdefault(f"{comp.arg}_URL", comp.url)
        args.setdefault(f"{comp.arg}_REF", comp.ref)
    if spec.components and "HARNESS_MARCH" not in args:  # a given baseline is used as is (never looked up)
        args["HARNESS_MARCH"] = portable_march()
    args.update(
        HARNESS_SYSTEM=system,
        HARNESS_UPSTREAM_REF=spec.upstream_ref,
        HARNESS_VERSION=__version__,
        HARNESS_SOURCE=provenance or ("git" if spec.components else "packages"),
    )
    return args


def _dockerfile(system: str) -> Path:
    """The Dockerfile of ``system`` (``docker/<system>/Dockerfile`` for a name without a declared image)."""
    spec = image_specs().get(system)
    return (spec.context_dir if spec is not None else DOCKER_DIR / system) / "Dockerfile"


def _stream_build(system: str, tag: str, context: bytes, args: dict[str, str], nocache: bool,
                  on_log: Callable[[str], None] | None) -> str | None:
    """Run the engine's build of ``context`` as ``tag``, passing each log line to ``on_log``; the built image id
    (None when the engine did not report it). A failing step raises DockerError with the last log lines."""
    tail: list[str] = []
    image_id = None
    try:
        stream = client().api.build(
            fileobj=io.BytesIO(context), custom_context=True, encoding="gzip", tag=tag, buildargs=args,
            network_mode="host", rm=True, forcerm=True, nocache=nocache, decode=True, pull=False,
        )  # fmt: skip
        for chunk in stream:
            if "error" in chunk:
                detail = chunk.get("errorDetail", {}).get("message", chunk["error"])
                raise DockerError(
                    f"building {tag} failed: {detail.strip()}",
                    file=_dockerfile(system),
                    hint="last log lines: " + " | ".join(tail[-8:]),
                )
            text = chunk.get("stream")
            for line in text.rstrip("\n").split("\n") if text else ():
                tail.append(line)
                del tail[:-50]
                if on_log is not None:
                    on_log(line)
            aux = chunk.get("aux")
            if isinstance(aux, dict) and "ID" in aux:
                image_id = aux["ID"]
    except DockerError:
        raise
    except Exception as exc:
        raise DockerError(f"building {tag} failed: {exc}", file=_dockerfile(system)) from None
    return image_id

@dataclass
class SystemStatus:
    """One row of ``harness systems``: ``local`` / ``docker`` are None when usable, else the reason they are not."""

    system: str
    backends: tuple[str, ...]
    description: str
    image: str | None
    image_present: bool | None
    image_ref: str | None
    local: str | None
    docker: str | None

    @property
    def usable_backends(self) -> tuple[str, ...]:
        """The backends this system can run on now, in its order of preference (the default one first)."""
        return tuple(b for b in self.backends if (self.local if b == "local" else self.docker) is None)

    @property
    def ready(self) -> bool:
        """True when the system's default backend (the first) can run it now."""
        return bool(self.backends) and self.backends[0] in self.usable_backends


def system_statuses() -> list[SystemStatus]:
    """Every registered system, its backends and whether its wheel/binary (local) or image (docker) is present."""
    from harness.docker_engine import engine_available, image_labels
    from harness.run.systems import registry

    engine_reason = engine_available()
    rows = []
    for name, cls in registry().items():
        runner = cls()
        local = runner.unavailable_reason("local") if "local" in cls.backends else "no local backend"
        image = getattr(cls, "docker_image", None)
        present: bool | None = None
        ref = None
        if "docker" not in cls.backends or not image:
            docker_reason: str | None = "no docker backend"
        elif engine_reason is not None:
            docker_reason = "Docker engine unreachable (run .ci/docker-engine.sh)"
        else:
            labels = image_labels(image)
            present = labels is not None
            ref = (labels or {}).get(LABEL_REF)
            docker_reason = None if present else f"image {image} not built (harness build --system {name})"
        rows.append(SystemStatus(name, tuple(cls.backends), getattr(cls, "description", ""), image, present, ref,
                                 local, docker_reason))  # fmt: skip
    return rows
