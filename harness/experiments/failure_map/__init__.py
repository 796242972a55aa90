"""``harness failure-map``: systems over a lighting x wind grid of synthetic sequences (:mod:`.run`), the grid and
what is read back from it (:mod:`.grid`), the per-frame loss model (:mod:`.loss_model`, :mod:`.loss_summary`), its
figures (:mod:`.plots`) and documents (:mod:`.document`).
"""
