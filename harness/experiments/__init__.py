"""Experiments: sweeps over systems x datasets x parameters x repeats, statistics, reports, nightly regression.

One sub-package per product, over a shared part:

- shared, over the pure statistics of :mod:`harness.stats` (``pairtest``: every p-value, effect size and interval;
  ``arms``: summaries and comparisons): ``config`` (experiment files, the study's claims among them);
  ``document`` (sections, tables, pages); ``palette`` (the figures' colours); ``runframes`` (one run's frames,
  reference and aligned segments) -> ``verdicts`` (the arms tested against each other, the study's verdicts,
  ``verdicts.csv``);
- :mod:`.sweep`: ``sweepdir`` (the sweep directory) -> ``checks`` (what is refused before a run starts) -> ``run``;
- :mod:`.study`: the paper study of a report, the paper's claims read from the experiment, and its figures;
- :mod:`.report`: ``plots`` (figures) -> ``runpage`` -> ``build`` (``harness report``, which adds the study: the
  report imports the study, never the reverse);
- :mod:`.failure_map`: the lighting x wind map, its loss model, figures and documents;
- :mod:`.nightly`: ``baselines`` -> ``history`` -> ``figures`` -> ``page`` -> ``run`` (the regression against the
  baseline, and the history page of every night).

harness.cli.experiments and harness.cli.failure_map sit on top.
"""

from harness.experiments.config import Experiment, load_experiment, parse_experiment
from harness.experiments.nightly.run import NightlyResult, run_nightly
from harness.experiments.sweep.run import SweepEvent, SweepResult, run_sweep

__all__ = [
    "Experiment",
    "NightlyResult",
    "SweepEvent",
    "SweepResult",
    "load_experiment",
    "parse_experiment",
    "run_sweep",
    "run_nightly",
]
