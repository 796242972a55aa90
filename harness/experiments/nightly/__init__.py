"""The nightly regression: a small sweep against a saved baseline (:mod:`.run`, :mod:`.baselines`)."""
