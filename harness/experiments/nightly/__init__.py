"""The nightly regression: a small sweep against a saved baseline (:mod:`.run`, :mod:`.baselines`), and the history
of every night (:mod:`.history` in the results database, :mod:`.figures` and :mod:`.page` for its page)."""
