"""Image sequences: the Sequence model, one reader per source format, and the catalog of named datasets."""
