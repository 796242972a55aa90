"""The catalog of named datasets (the paper's Table I and beyond) and ``open_sequence``, the one entry point.

A catalog dataset lives under ``harness.settings.data_root()/<storage>``: either in the canonical layout (what
``prepare_dataset`` writes by default), in any other supported layout, or as a recorded pointer
(``pointer.json``: the user's own copy, its format and reader options). The synthetic entries are declared by
the generator (``harness.synth.embedded``) and generated on first use by ``harness.synth.ensure_dataset``.
"""

from __future__ import annotations

import functools
import logging
import re
from collections.abc import Iterator, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from harness.calibration import Calibration
from harness.datasets.catalog_entry import CatalogEntry as CatalogEntry  # the entry type, defined below the catalog
from harness.datasets.layouts import detect_format, open_path
from harness.datasets.sequence import Sequence
from harness.errors import DatasetError, closest
from harness.formats.calibration_yaml import read_calibration_yaml
from harness.formats.dataset_pointer import POINTER, read_pointer
from harness.formats.entry_checksum import verify_entry
from harness.formats.manifest import MANIFEST, read_manifest
from harness.settings import data_root, names_a_path

log = logging.getLogger(__name__)

CALIBRATIONS_DIR = Path(__file__).resolve().parents[2] / "calibrations"
SPLIT_OPTION = "canopy_entry_s"


_SFU_HOW = (
    "Download the dry session (camera_stereo_left-dry-a.tar / -dry-b.tar and navsat_fix-dry-*.tgz) from the SFU "
    "Mountain page or its Academic Torrents release, extract both into one folder, then "
    "`harness dataset prepare {name} --from FOLDER --split-s SECONDS` (the time, from the first frame, at which "
    "the trail enters the canopy) and supply your camera calibration with --calibration FILE."
)
_HILLWOOD_HOW = (
    "Hillwood was recorded by the paper's authors and is not public: obtain the videos from them, then "
    "`harness dataset prepare {name} --from VIDEO_OR_BAG --calibration FILE`."
)
_TUM_MONO_HOW = (
    "Download a sequence (sequence_XX.zip) from the TUM monoVO page, extract it, then "
    "`harness dataset prepare {name} --from sequence_XX` (camera.txt, pcalib.txt and vignette.png are kept)."
)

_ENTRIES = [
    CatalogEntry(
        name="sfu_forest",
        paper_name="SFU Forest",
        environment="forest",
        description="SFU Mountain, dry, after the trail enters the canopy",
        format="sfu",
        source="https://autonomy.cs.sfu.ca/sfu-mountain-dataset/ (bring your own)",
        how_to_get=_SFU_HOW.format(name="sfu_forest"),
        calibration="sfu",
        fps=30,
        resolution=(752, 480),
        ground_truth="GPS only (coarse, not latency-aligned)",
        gps=True,
        storage="sfu_dry",
        split="after",
    ),
    CatalogEntry(
        name="sfu_road",
        environment="structured_outdoor",
        description="SFU Mountain, dry, open road before the canopy",
        format="sfu",
        source="https://autonomy.cs.sfu.ca/sfu-mountain-dataset/ (bring your own)",
        how_to_get=_SFU_HOW.format(name="sfu_road"),
        calibration="sfu",
        fps=30,
        resolution=(752, 480),
        ground_truth="GPS only (coarse, not latency-aligned)",
        gps=True,
        storage="sfu_dry",
        split="before",
    ),
    CatalogEntry(
        name="hillwood_ar",
        paper_name="Hillwood UAV",
        environment="forest",
        description="Hillwood forest, Parrot AR.Drone (3 videos)",
        format=None,
        source="bring your own",
        how_to_get=_HILLWOOD_HOW.format(name="hillwood_ar"),
        calibration="hillwood_ar",
        fps=15,
        resolution=(320, 240),
    ),
    CatalogEntry(
        name="hillwood_bebop",
        paper_name="Hillwood UAV",
        environment="forest",
        description="Hillwood forest, Parrot Bebop",
        format=None,
        source="bring your own",
        how_to_get=_HILLWOOD_HOW.format(name="hillwood_bebop"),
        calibration="hillwood_bebop",
        fps=30,
        resolution=(1920, 1080),
    ),
    CatalogEntry(
        name="bebop_indoor",
        environment="structured_indoor",
        description="Office video from the Bebop used for Hillwood",
        format=None,
        source="bring your own",
        how_to_get=_HILLWOOD_HOW.format(name="bebop_indoor"),
        calibration="bebop_indoor",
        fps=30,
        resolution=(1920, 1080),
    ),
    CatalogEntry(
        name="tum_mono_indoor",
        environment="structured_indoor",
        description="TUM monoVO, an indoor (office) sequence",
        format="tum_mono",
        source="https://cvg.cit.tum.de/data/datasets/mono-dataset (bring your own)",
        how_to_get=_TUM_MONO_HOW.format(name="tum_mono_indoor"),
        fps=50,
        resolution=(1280, 1024),
        ground_truth="start and end segments only (loop sequences)",
    ),
    CatalogEntry(
        name="tum_mono_outdoor",
        environment="structured_outdoor",
        description="TUM monoVO, an outdoor (urban) sequence",
        format="tum_mono",
        source="https://cvg.cit.tum.de/data/datasets/mono-dataset (bring your own)",
        how_to_get=_TUM_MONO_HOW.format(name="tum_mono_outdoor"),
        fps=30,
        resolution=(1280, 1024),
        ground_truth="start and end segments only (loop sequences)",
    ),
    CatalogEntry(
        name="kitti",
        environment="structured_outdoor",
        description="KITTI odometry, a sequence with ground truth (00-10)",
        format="kitti",
        source="https://www.cvlibs.net/datasets/kitti/eval_odometry.php (registration; bring your own)",
        how_to_get="Download data_odometry_gray.zip and data_odometry_poses.zip (after registering), "
        "extract, then `harness dataset prepare kitti --from dataset/sequences/00`.",
        calibration="kitti_00-02",
        fps=10,
        resolution=(1241, 376),
        ground_truth="GPS/INS poses (00-10)",
    ),
    CatalogEntry(
        name="euroc",
        environment="structured_indoor",
        description="EuRoC MAV V1_01_easy, cam0",
        format="euroc",
        source="https://projects.asl.ethz.ch/datasets/euroc-mav/",
        url="http://robotics.ethz.ch/~asl-datasets/ijrr_euroc_mav_dataset/vicon_room1/V1_01_easy/V1_01_easy.zip",
        how_to_get="`harness dataset fetch euroc`, or download V1_01_easy.zip (ASL format) yourself and "
        "`harness dataset prepare euroc --from V1_01_easy.zip`.",
        calibration="euroc_cam0",
        fps=20,
        resolution=(752, 480),
        ground_truth="Vicon mocap (body frame; T_BS applied)",
    ),
    CatalogEntry(
        name="tum_rgbd_fr1_xyz",
        environment="structured_indoor",
        description="TUM RGB-D freiburg1_xyz (colour camera)",
        format="tum_rgbd",
        source="https://cvg.cit.tum.de/data/datasets/rgbd-dataset",
        url="https://cvg.cit.tum.de/rgbd/dataset/freiburg1/rgbd_dataset_freiburg1_xyz.tgz",
        how_to_get="`harness dataset fetch tum_rgbd_fr1_xyz`, or download the .tgz and prepare it.",
        calibration="tum_rgbd_fr1",
        fps=30,
        resolution=(640, 480),
        ground_truth="mocap",
    ),
    CatalogEntry(
        name="unreal",
        paper_name="Unreal",
        environment="simulated_forest",
        description="Unreal Engine forest flythrough (paper's simulated data)",
        format=None,
        source="bring your own",
        how_to_get="Render or obtain the videos / frame folders, then `harness dataset prepare unreal --from "
        "PATH --calibration FILE` (the camera model of your render settings).",
        calibration="unreal",
        fps=30,
        resolution=(640, 480),
    ),
]



def _forest_entries() -> list[CatalogEntry]:
    from harness.datasets.catalog_forest import FOREST_ENTRIES  # its entries are built from CatalogEntry above

    return FOREST_ENTRIES


class _Catalog(Mapping[str, CatalogEntry]):
    """Every entry by name, in listing order: the datasets above, the embedded synthetic ones, the forest datasets
    in their published layouts. The synthetic entries are those of the generator's catalog
    (:func:`harness.synth.embedded.catalog_entries`, declared once there), read on the first look-up, so that a
    look-up of another entry does not import the generator."""

    @functools.cached_property
    def _entries(self) -> dict[str, CatalogEntry]:
        from harness.synth.embedded import catalog_entries

        return {e.name: e for e in (*_ENTRIES, *catalog_entries(), *_forest_entries())}

    def __getitem__(self, name: str) -> CatalogEntry:
        return self._entries[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)


CATALOG: Mapping[str, CatalogEntry] = _Catalog()


def get_entry(name: str | CatalogEntry) -> CatalogEntry:
    """The catalog entry named ``name`` (an entry is returned as is); DatasetError with the closest name."""
    if isinstance(name, CatalogEntry):
        return name
    if name not in CATALOG:
        raise DatasetError(f"unknown dataset '{name}'", field="dataset", expected="one of: " + ", ".join(CATALOG),
                           hint=closest(str(name).split(":")[0], CATALOG) or None)
    return CATALOG[name]


def shipped_calibration(stem: str) -> Calibration:
    """A calibration shipped in ``calibrations/<stem>.yaml``."""
    return read_calibration_yaml(CALIBRATIONS_DIR / f"{stem}.yaml")


SEQUENCE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def dataset_dir(entry: CatalogEntry, root: Path | None = None, sequence: str | None = None) -> Path:
    """Where ``entry`` (or one of its sequences, e.g. KITTI '05') is prepared under the data root."""
    d = (root or data_root()) / entry.folder
    if sequence is None:
        return d
    if not SEQUENCE_NAME.match(sequence):
        raise DatasetError(
            f"invalid sequence name '{sequence}'", field="sequence", expected="letters, digits, '_', '.', '-'"
        )
    return d / sequence


def parse_name(value: str) -> tuple[CatalogEntry, str | None] | None:
    """``'kitti'`` -> (entry, None); ``'kitti:05'`` -> (entry, '05'); anything else -> None."""
    name, sep, sequence = value.partition(":")
    if name not in CATALOG or (sep and not sequence):
        return None
    return CATALOG[name], (sequence or None)


def _is_prepared_dir(d: Path) -> bool:
    return (d / POINTER).is_file() or (d / "times.txt").is_file() or (d / MANIFEST).is_file()


def prepared_sequences(entry: CatalogEntry, root: Path | None = None) -> list[str]:
    """Names of the sequences prepared under ``entry`` (``harness dataset prepare NAME --sequence S``)."""
    d = dataset_dir(entry, root)
    if not d.is_dir():
        return []
    return sorted(p.name for p in d.iterdir() if p.is_dir() and not p.name.startswith(".") and _is_prepared_dir(p))


def locate(
    entry: CatalogEntry, root: Path | None = None, sequence: str | None = None
) -> tuple[Path, str | None, dict[str, Any]] | None:
    """(path, format, recorded options) of a prepared dataset (or one of its sequences), None if not prepared.

    Without ``sequence``, an entry prepared only as sequences resolves to its only sequence; with several it is a
    DatasetError listing them.
    """
    d = dataset_dir(entry, root, sequence)
    if sequence is None and not _is_prepared_dir(d):
        seqs = prepared_sequences(entry, root)
        if len(seqs) == 1:
            return locate(entry, root, seqs[0])
        if len(seqs) > 1:
            raise DatasetError(
                f"'{entry.name}' holds {len(seqs)} prepared sequences",
                field="sequence",
                expected=", ".join(f"{entry.name}:{q}" for q in seqs),
            )
    if (d / POINTER).is_file():
        return read_pointer(d)
    if d.is_dir() and any(d.iterdir()):
        return d, None, dict(read_manifest(d, strict=True).get("catalog_options", {}))
    return None


def _not_prepared(entry: CatalogEntry, root: Path | None, sequence: str | None = None) -> DatasetError:
    how = entry.how_to_get or f"`harness dataset prepare {entry.name} --from PATH`"
    label = f"{entry.name}:{sequence}" if sequence else entry.name
    if sequence:
        how = f"`harness dataset prepare {entry.name} --sequence {sequence} --from PATH`; " + how
    return DatasetError(
        f"dataset '{label}' is not prepared (source: {entry.source})",
        file=dataset_dir(entry, root, sequence),
        hint=how,
    )


def looks_like_path(value: str | Path) -> bool:
    """Whether ``value`` is a path rather than a catalog entry: :func:`~harness.settings.names_a_path`, or a bare
    name that exists here."""
    return names_a_path(value) or Path(value).expanduser().exists()


def unknown_dataset(name_or_path: str | Path) -> DatasetError:
    """The error for a value that is neither a catalog name nor an existing path (with the closest name)."""
    return DatasetError(
        f"unknown dataset '{name_or_path}' and no such path",
        field="dataset",
        expected="a path or one of: " + ", ".join(CATALOG),
        hint=closest(str(name_or_path).split(":")[0], CATALOG) or None,
    )


def open_sequence(name_or_path: str | Path, **options: Any) -> Sequence:
    """Open a catalog dataset by name (``'kitti'``, or ``'kitti:05'`` for one of its prepared sequences) or any
    supported layout by path.

    Options: ``format`` (force a reader), ``crop`` (default: the entry's default crop), ``canopy_entry_s`` (SFU
    split, seconds from the first frame), ``progress`` (a :data:`harness.progress.ProgressFn` receiving the synthetic
    generation), ``root`` (data root override); everything else goes to the reader (e.g. ``calibration``,
    ``topic``, ``fps``, ``times``, ``camera``).
    """
    crop = options.pop("crop", None)
    root = options.pop("root", None)
    parsed = parse_name(name_or_path) if isinstance(name_or_path, str) else None
    if parsed is not None:
        entry, sequence = parsed
        seq = _open_entry(entry, Path(root) if root else None, options, sequence)
        crop = entry.default_crop if crop is None else crop
    elif looks_like_path(name_or_path):
        fmt = options.pop("format", None)
        for key in ("progress", SPLIT_OPTION):
            options.pop(key, None)
        seq = open_path(Path(name_or_path), fmt, **options)
    else:
        raise unknown_dataset(name_or_path)
    return seq.crop(crop) if crop not in (None, "none") else seq


def _open_entry(entry: CatalogEntry, root: Path | None, options: dict[str, Any], sequence: str | None) -> Sequence:
    progress = options.pop("progress", None)
    split_s = options.pop(SPLIT_OPTION, None)
    if entry.format == "synthetic":
        # on first use only: importing the generator is slow, and no other entry needs it
        from harness import synth

        path = synth.ensure_dataset(entry.name, root or data_root(), progress=progress)
        seq = open_path(path, "canonical", **options)
        return replace(seq, name=entry.name)
    if sequence is None and not _is_prepared_dir(dataset_dir(entry, root)):
        only = prepared_sequences(entry, root)
        sequence = only[0] if len(only) == 1 else None  # several: locate() lists them
    found = locate(entry, root, sequence)
    if found is None:
        raise _not_prepared(entry, root, sequence)
    path, fmt, recorded = found
    if not path.exists():
        raise DatasetError(
            f"the recorded copy of '{entry.name}' is gone",
            file=path,
            hint=f"prepare it again: harness dataset prepare {entry.name} --from PATH",
        )
    _check_prepared_copy(entry, path)
    split_s = split_s if split_s is not None else recorded.pop(SPLIT_OPTION, None)
    recorded.pop(SPLIT_OPTION, None)
    fmt = options.pop("format", None) or fmt or detect_format(path)
    # the entry's reader options are for its own format, not for a converted (canonical) copy
    base = entry.reader_options if fmt == entry.format else {}
    reader_opts = {**base, **recorded, **options}
    seq = open_path(path, fmt, **reader_opts)
    if seq.source_calibration.placeholder and entry.calibration:
        cal = shipped_calibration(entry.calibration)
        log.warning(
            "%s: using the calibration template calibrations/%s.yaml%s",
            entry.name,
            entry.calibration,
            " (user_supplied: replace it with your own)" if cal.user_supplied else "",
        )
        seq = replace(seq, source_calibration=cal, calibration_after=None)
    seq = replace(seq, name=f"{entry.name}:{sequence}" if sequence else entry.name)
    if entry.split is not None:
        seq = _split(seq, entry, split_s)
    return seq


def _check_prepared_copy(entry: CatalogEntry, path: Path) -> None:
    """Refuse a copy made by `harness dataset prepare` that changed on disk since (its checksum,
    :mod:`harness.formats.entry_checksum`); a dataset linked in place (a pointer) is the user's own and not checked.
    It is refused rather than made again: the copy may be all that is left of the source, and the calibration it
    was prepared with is one of its files."""
    manifest = read_manifest(path)
    if manifest.get("dataset") != entry.name:
        return
    problem = verify_entry(path)
    if problem is not None:
        source = manifest.get("source") if Path(str(manifest.get("source"))).exists() else "PATH"
        sequence = f" --sequence {path.name}" if manifest.get("sequence") else ""
        raise DatasetError(
            f"the prepared copy of '{entry.name}' changed on disk since it was prepared ({problem})", file=path,
            hint=f"prepare it again: harness dataset prepare {entry.name} --from {source}{sequence} --overwrite",
        )  # fmt: skip


def _split(seq: Sequence, entry: CatalogEntry, split_s: float | None) -> Sequence:
    if split_s is None:
        raise DatasetError(
            f"'{entry.name}' is one part of a session split where the trail enters the canopy, "
            "but no split time is set",
            field=SPLIT_OPTION,
            expected="seconds from the first frame",
            hint=f"prepare it with the split: `harness dataset prepare {entry.name} --from PATH --split-s S` (from "
            f"Python: open_sequence('{entry.name}', {SPLIT_OPTION}=S))",
        )
    split_s = float(split_s)
    if entry.split == "before":
        return seq.time_range(None, split_s)
    t = seq.timestamps_s
    keep = t > t[0] + split_s if len(t) else t
    return seq._select(seq.source_indices[keep])

