"""Which scene families the realism measurement (:mod:`harness.synth.realism_families`) covers: every synthetic
family an experiment runs on, and every structured synthetic reference its study compares appearance with, each
held to what it stands for (the calm forest to the paper's Unreal reading, a structured scene to the structured
ranges, the other forests to real footage)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from harness.catalog.named import CATALOG
from harness.datasets.catalog_entry import STRUCTURED_ENVIRONMENTS
from harness.experiments.config import load_experiment
from harness.experiments.scenes import SceneFamily
from harness.experiments.study.claims import analogue_environment, paper_analogue
from harness.synth.embedded import CATALOG_NAMES
from harness.synth.realism_families import REAL, STRUCTURED, UNREAL, Family, HeldTo


def _held_to(name: str, analogue: str | None) -> HeldTo:
    if analogue_environment(analogue) == "simulated_forest":  # the paper's game-engine forest
        return UNREAL  # type: ignore[return-value]
    if CATALOG[name].environment in STRUCTURED_ENVIRONMENTS:
        return STRUCTURED  # type: ignore[return-value]
    return REAL  # type: ignore[return-value]


def study_families(experiment_files: Iterable[str | Path]) -> dict[str, Family]:
    """Label (the catalog name) -> family of every synthetic scene family of the experiments in
    ``experiment_files`` and of every structured synthetic catalog entry in their ``study.appearance_datasets``
    (with the entry's own parameters)."""
    out: dict[str, Family] = {}
    for path in experiment_files:
        exp = load_experiment(path)
        for entry in exp.datasets:
            if isinstance(entry, SceneFamily) and isinstance(entry.scenes, int) and entry.name not in out:
                held = _held_to(entry.name, paper_analogue(entry.name, exp.study) if exp.study else None)
                out[entry.name] = Family(entry.name, dict(entry.synth), held)
        for name in exp.study.appearance_datasets if exp.study else []:
            if name in CATALOG_NAMES and name not in out and CATALOG[name].environment in STRUCTURED_ENVIRONMENTS:
                out[name] = Family(name, {}, STRUCTURED)  # type: ignore[arg-type]
    return out
