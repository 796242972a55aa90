"""The embedded default datasets: synthetic sequences generated on first use into the data root, then reused."""

from __future__ import annotations

import logging
import os
from pathlib import Path

from harness.datasets.canonical import is_canonical
from harness.datasets.catalog_entry import CatalogEntry
from harness.errors import ConfigError, DatasetError
from harness.filelock import exclusive_lock, lock_file, remove_stale_temporaries
from harness.formats.entry_checksum import verify_entry
from harness.formats.manifest import MANIFEST, read_manifest
from harness.progress import ProgressFn
from harness.synth.generate import GENERATOR_VERSION, generate
from harness.synth.presets import SynthParams, make_params, merge_overrides, validate_params

log = logging.getLogger(__name__)

# The embedded datasets, declared once: catalog name -> (preset, overrides); the datasets catalog lists them from
# here (catalog_entries). 640x480, seed 0; 300 frames at 15 Hz (20 s) except the long trails.
_CATALOG: dict[str, tuple[str, dict]] = {
    "synthetic_forest": ("forest", {"frames": 300, "fps": 15.0, "seed": 0}),
    "synthetic_forest_calm": ("forest_calm", {"frames": 300, "fps": 15.0, "seed": 0}),
    "synthetic_trail": ("trail", {"frames": 300, "fps": 15.0, "seed": 0}),
    "synthetic_survey": ("survey", {"frames": 300, "fps": 15.0, "seed": 0}),
    "synthetic_sideways": ("sideways", {"frames": 300, "fps": 15.0, "seed": 0}),
    # 300 m out and back at 1.4 m/s: 4320 frames at 10 Hz (432 s, 602 m); about 0.9 GB of PNGs
    "synthetic_trail_long": ("trail_long", {"frames": 4320, "fps": 10.0, "seed": 0}),
    # the long trail's walk, light and canopy GNSS at a length a lockstep study can afford: 25 m out and back,
    # 360 frames at 10 Hz (36 s)
    "synthetic_trail_return": ("trail_long", {"frames": 360, "fps": 10.0, "seed": 0, "motion": {"length_m": 25.0}}),
    # the structured reference: a street of facades on the trail's walk (5 cm a frame at 15 Hz, as the forests)
    "synthetic_street": ("street", {"frames": 300, "fps": 15.0, "seed": 0}),
}
CATALOG_NAMES: tuple[str, ...] = tuple(_CATALOG)


#: What each motion profile films, in a catalog entry's description.
_PROFILE_WORDS = {
    "trail": "forest-trail walk",
    "drone": "forest flight",
    "survey": "nadir survey flight over the forest floor",
    "sideways": "hand-held sideways walk past nearby trunks",
}


def describe(params: SynthParams) -> str:
    """One line on what the generator makes of ``params``: the motion, its length, the weather, the GPS, the
    frames and the preset."""
    m = params.motion
    what = ("street walk between brick and plaster facades" if params.scene.kind == "street"
            else _PROFILE_WORDS[m.profile])
    parts = [f"Generated {what}" + (" without wind or light flicker"
                                     if params.wind == 0 and params.lighting == 0 else ""),
             f"{m.length_m:g} m" + (" out and back" if m.return_leg else "")]
    if params.gps.enabled and params.gps.multipath_per_min > 0:
        parts.append("canopy-degraded GPS")
    parts.append(f"{params.frames} frames at {params.fps:g} Hz (harness.synth preset '{params.preset}')")
    return ", ".join(parts)


def catalog_entries() -> list[CatalogEntry]:
    """The datasets catalog's entries of the embedded datasets, each described from its generator parameters."""
    out = []
    for name in _CATALOG:
        params = catalog_params(name)
        out.append(CatalogEntry(
            name=name, description=describe(params), format="synthetic", source="generated on first use",
            environment="structured_outdoor" if params.scene.kind == "street" else "forest",
            fps=params.fps, resolution=(params.camera.width, params.camera.height), ground_truth="exact (rendered)",
            gps=params.gps.enabled,
        ))  # fmt: skip
    return out


def catalog_preset(catalog_name: str) -> str | None:
    """The generator preset a catalog entry is made from; None for a name that is not one."""
    entry = _CATALOG.get(catalog_name)
    return entry[0] if entry else None


def catalog_params(catalog_name: str, overrides: dict | None = None) -> SynthParams:
    """The generator parameters of a catalog entry, with ``overrides`` (nested as :func:`make_params` takes them)
    merged over the entry's own; DatasetError listing the valid names for an unknown one."""
    if catalog_name not in _CATALOG:
        raise DatasetError(f"unknown synthetic dataset '{catalog_name}'", field="name",
                           expected=", ".join(CATALOG_NAMES))
    preset, over = _CATALOG[catalog_name]
    return make_params(preset, **merge_overrides(over, overrides or {}))


def read_generator_params(path: Path) -> SynthParams | None:
    """The generator parameters recorded in the manifest.json of a dataset made by :func:`ensure_generated`; None
    for a dataset that was not generated here (no manifest, or one without valid parameters)."""
    try:
        return SynthParams.model_validate(read_manifest(Path(path))["params"])
    except (KeyError, TypeError, ValueError):
        return None


def _is_current(path: Path, params: SynthParams) -> bool:
    if not is_canonical(path) or not (path / MANIFEST).is_file():
        return False
    man = read_manifest(path)
    if man.get("generator_version") != GENERATOR_VERSION or not isinstance(man.get("params"), dict):
        return False
    # compared as validated parameters: a field added since (at its default, which renders the same bytes) keeps
    # an older dataset current
    try:
        return validate_params(man["params"]) == params
    except ConfigError:
        return False


def ensure_dataset(catalog_name: str, root: Path, progress: ProgressFn | None = None,
                   workers: int | None = None) -> Path:
    """Return ``root/<catalog_name>``, generating it first if absent or made by other parameters.

    Generation writes to a temporary directory and renames it into place, under a lock file, so concurrent callers
    and crashes never see a half dataset; the temporaries of writers that were killed are removed first.
    ``progress`` receives the frames generated (task ``generate <name>``).
    """
    return ensure_generated(catalog_params(catalog_name), Path(root) / catalog_name, progress=progress,
                            workers=workers)


def ensure_generated(
    params: SynthParams, out: Path, progress: ProgressFn | None = None, workers: int | None = None
) -> Path:
    """Return ``out``, generating the sequence of ``params`` there first unless it holds exactly that sequence
    (same parameters and generator version, read from its manifest) unchanged since (its checksum,
    :mod:`harness.formats.entry_checksum`: a frame cut short or a ground truth edited is generated again, with a
    warning). Atomic and locked as :func:`ensure_dataset`; ``progress`` as there."""
    out = Path(out)
    if _is_current(out, params) and verify_entry(out) is None:
        return out
    with exclusive_lock(lock_file(out)):
        current = _is_current(out, params)
        problem = verify_entry(out) if current else None
        if current and problem is None:
            return out
        remove_stale_temporaries(out)  # of this dataset, and of others whose writer died
        if problem is not None:
            log.warning("regenerating %s: it changed on disk since it was generated (%s)", out, problem)
        elif out.exists():
            log.warning("regenerating %s: it was made by other generator parameters", out)
        n_workers = workers if workers is not None else min(2, _cpu_count())
        generate(params, out, workers=n_workers, overwrite=True, name=out.name, progress=progress or None)
    return out


def _cpu_count() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)
