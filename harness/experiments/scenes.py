"""Scene families: the replicates of an experiment are scenes, not reruns.

An experiment's dataset entry is one scene (a catalog name or a path) or a family of scenes:

- a synthetic family, ``{name: synthetic_forest, scenes: 10, synth: {frames: 120, motion: {length_m: 6}}}``: the
  catalog entry's preset (same statistics of trees, light, wind and motion) with the overrides of ``synth``, one
  world and trajectory per seed 0..N-1, each generated once into ``data_root()/scenes/`` and reused;
- a real family, ``{name: sfu_forest, scenes: [sfu_dry, /data/sfu_wet]}``: several sequences of one environment,
  each one scene.

Every arm runs on every scene of a family; comparisons pair arms by scene (:mod:`harness.experiments.paired`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, field_validator, model_validator

from harness.errors import FieldValueError, HarnessError
from harness.settings import names_a_path

#: The folder under the data root that holds the generated scenes of synthetic families.
SCENES_DIR = "scenes"
MAX_SCENES = 200


class SceneFamily(BaseModel):
    """One dataset entry of an experiment that is a family of scenes (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(..., pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$", description="A synthetic catalog name "
                      "(scenes: a number), or the family's label (scenes: a list of datasets).")
    scenes: int | list[str] = Field(
        ..., description="Synthetic: the number of scenes, seeds 0..N-1; real: the datasets (catalog names or "
        "paths, relative to the file) that are the family's scenes."
    )
    repeat_scenes: int | None = Field(
        None, ge=0, description="How many of the scenes (the first ones) run the experiment's `repeats` times, to "
        "measure the systems' own nondeterminism; the others run once. Default: every scene runs `repeats` times."
    )
    synth: dict[str, Any] = Field(
        default_factory=dict, description="Generator overrides of every scene of a synthetic family (harness.synth "
        "parameters: frames, fps, motion.length_m, ...); the seed is the scene's."
    )

    @field_validator("scenes")
    @classmethod
    def _scene_count(cls, value: int | list[str]) -> int | list[str]:
        if isinstance(value, int) and not 1 <= value <= MAX_SCENES:
            raise ValueError(f"scenes must be 1..{MAX_SCENES}, got {value}")
        if isinstance(value, list):
            if not value:
                raise ValueError("scenes lists no dataset")
            dupes = sorted({v for v in value if value.count(v) > 1})
            if dupes:
                raise ValueError(f"scenes lists {dupes[0]!r} twice")
        return value

    @model_validator(mode="after")
    def _synthetic(self) -> SceneFamily:
        if isinstance(self.scenes, int):
            from harness.synth.embedded import CATALOG_NAMES

            if self.name not in CATALOG_NAMES:
                raise ValueError(f"a number of scenes needs a synthetic catalog name, got {self.name!r} (one of "
                                 f"{', '.join(CATALOG_NAMES)}; list the datasets of a real family instead)")
            if "seed" in self.synth:
                raise ValueError("synth.seed is the scene's (seeds 0..N-1); leave it out")
            try:
                self.scene_params(0)
            except HarnessError as exc:  # an override the generator refuses: named below synth
                words = "; ".join(w for w in (exc.message, exc.hint) if w)
                raise FieldValueError(f"synth.{exc.field}" if exc.field else "synth", words) from None
        elif self.synth:
            raise ValueError("synth applies to a synthetic family (scenes: a number) only")
        return self

    def scene_params(self, seed: int) -> Any:
        """The generator parameters (harness.synth.presets.SynthParams) of the family's scene ``seed``."""
        from harness.synth.embedded import catalog_params

        return catalog_params(self.name, {**self.synth, "seed": seed})


def _entry_kind(value: Any) -> str | None:
    if isinstance(value, (dict, SceneFamily)):
        return "family"
    return "name" if isinstance(value, str) else None


#: An experiment's dataset entry: one scene (a name or a path) or a family (a mapping); errors name the entry's
#: fields (datasets.0.scenes), not the union's branches.
DatasetEntry = Annotated[
    Annotated[str, Tag("name")] | Annotated[SceneFamily, Tag("family")],
    Discriminator(_entry_kind, custom_error_type="dataset_entry",
                  custom_error_message="expected a dataset name or path, or a scene family {name, scenes, synth}"),
]


def scene_repeats(entry: DatasetEntry, index: int, repeats: int) -> int:
    """The runs of each arm on scene ``index`` of ``entry`` (see SceneFamily.repeat_scenes)."""
    if isinstance(entry, SceneFamily) and entry.repeat_scenes is not None and index >= entry.repeat_scenes:
        return 1
    return repeats


@dataclass(frozen=True)
class Scene:
    """One scene of a family: its label (``seed3``, or the sequence's name), the dataset the runs open (a catalog
    name or an absolute path) and, for a generated scene, its generator parameters."""

    family: str
    label: str
    dataset: str
    params: Any = None  # SynthParams of a generated scene, else None


def family_name(entry: DatasetEntry) -> str:
    """The name an entry's arms carry: the family's name, or the dataset itself for a single scene."""
    return entry.name if isinstance(entry, SceneFamily) else entry


def entry_scenes(entry: DatasetEntry, base_dir: Path | None, data_root: Path | None = None) -> list[Scene]:
    """The scenes of one experiment dataset entry, in order (paths resolved against ``base_dir``)."""
    if isinstance(entry, str):
        dataset = resolve_dataset(entry, base_dir)
        return [Scene(entry, Path(dataset).name, dataset)]
    if isinstance(entry.scenes, list):
        return [Scene(entry.name, Path(d).name, resolve_dataset(d, base_dir)) for d in entry.scenes]
    if data_root is None:
        from harness.settings import data_root as default_root

        data_root = default_root()
    out = []
    for seed in range(entry.scenes):
        params = entry.scene_params(seed)
        blob = json.dumps(params.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
        digest = hashlib.sha256(blob.encode()).hexdigest()[:10]
        path = Path(data_root) / SCENES_DIR / f"{entry.name}_seed{seed}_{digest}"
        out.append(Scene(entry.name, f"seed{seed}", str(path), params))
    return out


def resolve_dataset(dataset: str, base_dir: Path | None) -> str:
    """A name stays as is; a path (:func:`names_a_path`) is made absolute against ``base_dir``."""
    if names_a_path(dataset):
        path = Path(dataset).expanduser()
        if not path.is_absolute() and base_dir is not None:
            path = (base_dir / path).resolve()
        return str(path)
    return dataset


def ensure_scenes(scenes: list[Scene], progress: Any = None) -> None:
    """Generate every generated scene that is not on disk yet (each once; cached by its parameters)."""
    from harness.synth.embedded import ensure_generated

    for scene in scenes:
        if scene.params is not None:
            ensure_generated(scene.params, Path(scene.dataset), progress=progress)
