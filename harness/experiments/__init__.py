"""Experiments: sweeps over systems x datasets x parameters x repeats, statistics, reports, nightly regression.

Layering: ``pairtest`` (every p-value, effect size and interval: pure numpy/scipy) -> ``stats`` (summaries and
comparisons), ``loss_model`` and the band math in ``nightly`` -> ``config`` (experiment files) ->
``sweepdir``/``baselines`` (files and tables) -> ``sweep``/``report``/``nightly`` (library API) ->
harness.cli.experiments. The reports: ``runframes`` (one run's frames, reference and aligned segments) ->
``plots``/``failure_plots`` (figures) and ``document`` (sections, tables, pages) -> ``verdicts`` (the study's
verdicts, ``verdicts.csv``) -> ``study`` -> ``report``; ``loss_summary`` and ``failure_report`` beside them for
``failure_map``.
"""

from harness.experiments.config import Experiment, load_experiment, parse_experiment
from harness.experiments.nightly import NightlyResult, run_nightly
from harness.experiments.sweep import SweepEvent, SweepResult, run_sweep

__all__ = [
    "Experiment",
    "NightlyResult",
    "SweepEvent",
    "SweepResult",
    "load_experiment",
    "parse_experiment",
    "run_nightly",
    "run_sweep",
]
