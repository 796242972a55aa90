"""``harness report``: a sweep's runs as tables, comparisons, verdicts and figures (Markdown and HTML), with one page
per run, in one folder that stands on its own.

:mod:`.build` writes the report, :mod:`.summary` its first screen (what was compared, the verdicts in words, the
outliers and failures, the arms table), :mod:`.runpage` the page of each run (with :mod:`.runplots`, its top-down
figure, and :mod:`.thumbs`, the frames around its losses), :mod:`.plots` draws the figures. What the report shares
with the study (:mod:`harness.experiments.runframes`, :mod:`harness.experiments.verdicts`) sits below both.
"""
