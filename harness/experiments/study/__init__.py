"""The paper-study section of ``harness report`` (:mod:`.build`): the sweep read as Garforth & Webb's study, each
finding beside the paper's claim as the experiment states it (``study:`` of the experiment file, read by
:mod:`.claims`), the paper's remaining findings (:mod:`.paper_findings`) and the study's figures (:mod:`.plots`,
:mod:`.density_plot`). It imports nothing of the report.
"""
