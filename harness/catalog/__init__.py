"""The named datasets: the catalog of every entry by name (:mod:`.named`: the datasets of the paper's Table I and
more, the forest datasets in their published layouts, the embedded synthetic ones), and what opens, prepares, fetches
and describes them (:mod:`.named`, :mod:`.prepare`, :mod:`.fetch`, :mod:`.info`). It sits above the dataset readers
and the synthetic generator, which it calls to generate a synthetic entry on first use; the lookup types it lists
(:class:`harness.datasets.catalog_entry.CatalogEntry`) sit below both. The package itself imports nothing."""
