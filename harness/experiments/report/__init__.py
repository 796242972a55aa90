"""``harness report``: a sweep's runs as tables, comparisons, verdicts and figures (Markdown and HTML).

:mod:`.build` writes the report, :mod:`.runframes` reads the runs' frames and their datasets' references,
:mod:`.verdicts` tests the arms against each other, :mod:`.plots` draws the figures.
"""
