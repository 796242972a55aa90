"""The paper's findings that the study's first sections leave out, each with the paper's claim beside it and a
verdict (agrees / differs / cannot tell, with why), computed from the sweep's run folders and store:

- :mod:`.appearance_order`: the orderings of the appearance statistics across the datasets (Fig. 3 and 4);
- :mod:`.clouds`: points per map, density along the tracked path, and the share on the ground (Fig. 2c);
- :mod:`.loops`: whether any system closed the loop on an out-and-back dataset, from its own output;
- :mod:`.families`: feature-based against direct methods.

:func:`paper_findings` builds them all; its ``rows`` go into ``study.json`` under ``paper_findings``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from harness.experiments.config import Experiment, StudyConfig
from harness.experiments.document import Section
from harness.experiments.study.appearance_order import appearance_tables, check_orderings, ordering_section
from harness.experiments.study.clouds import cloud_rows, cloud_section, cloud_verdicts
from harness.experiments.study.families import family_rows, family_section, family_summaries, family_verdict_rows
from harness.experiments.study.geometry import DatasetReference
from harness.experiments.study.loops import loop_rows, loop_section
from harness.experiments.study.testable import family_of
from harness.experiments.sweep.sweepdir import SweepRun, finished_runs


@dataclass
class PaperFindings:
    """The sections (in report order), the figures they draw, notes, and the rows for ``study.json``."""

    sections: list[Section] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    rows: dict[str, Any] = field(default_factory=dict)
    verdict_rows: list[dict[str, Any]] = field(default_factory=list)  # the families' tests, for verdicts.csv


def paper_findings(experiment: Experiment, runs: list[SweepRun], refs: dict[str, DatasetReference], out_dir: Path,
                   fig_dir: Path) -> PaperFindings:
    """Every finding of this package on the sweep's ``runs`` (``refs``: each dataset's reference, as the study
    computed them); figures under ``fig_dir``."""
    study = experiment.study or StudyConfig()
    done = finished_runs(runs)
    out = PaperFindings()
    tables = appearance_tables(study.appearance_datasets, out.notes, study)
    orderings = check_orderings(tables, experiment.alpha)
    clouds, aligned = cloud_rows(done, refs)
    verdicts = cloud_verdicts(clouds, list(dict.fromkeys(family_of(r) for r in done)), experiment.alpha, study, refs)
    loops = loop_rows(done, refs, experiment.systems, study)
    families = family_rows(done, study, experiment.alpha, experiment.bootstrap, experiment.seed)
    out.verdict_rows = family_verdict_rows(families, experiment.alpha)
    summaries = family_summaries(done, study)
    out.sections = [
        ordering_section(orderings, tables),
        cloud_section(clouds, verdicts, aligned, done, refs, out_dir, fig_dir, out.figures, study),
        loop_section(loops, study),
        family_section(families, summaries, study),
    ]
    out.rows = {
        "appearance_orderings": [{**asdict(c.ordering), "verdict": c.verdict, "why": c.why,
                                  "pairs": [asdict(p) for p in c.pairs]} for c in orderings],
        "appearance_roles": {name: role for name, (role, _) in tables.items()},
        "point_clouds": [asdict(r) for r in clouds],
        "point_cloud_verdicts": [asdict(v) for v in verdicts],
        "loop_closure": [asdict(r) for r in loops],
        "families": [r.to_dict() for r in families],
        "family_summaries": [asdict(f) for f in summaries],
    }
    return out
