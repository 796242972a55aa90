"""Image sequences: the Sequence model (:mod:`harness.datasets.sequence`), one reader per source layout
(:data:`harness.datasets.layouts.FORMATS`) and the type of a catalog entry (:mod:`.catalog_entry`); the catalog of
named datasets, above this package and the synthetic generator, is :mod:`harness.catalog.named`, whose
:func:`~harness.catalog.named.open_sequence` is the one entry point: a catalog name or a path in any supported
layout. The package itself imports nothing, so a module that needs one of its parts (the synthetic generator needs
the canonical layout) does not load the catalog with it.
"""
