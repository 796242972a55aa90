"""ORB vocabularies (DBoW2 text): training by hierarchical k-means, the default vocabulary, checks and provenance."""

from harness.vocab.build import (
    MIN_LEVELS,
    VocabularyBuild,
    build_vocabulary,
    check_vocabulary,
    file_sha256,
    read_header,
    read_vocabulary,
    vocabulary_info,
    write_vocabulary,
)
from harness.vocab.default import default_vocabulary, default_vocabulary_path, resolve_vocabulary

__all__ = [
    "MIN_LEVELS",
    "VocabularyBuild",
    "build_vocabulary",
    "check_vocabulary",
    "default_vocabulary",
    "default_vocabulary_path",
    "file_sha256",
    "read_header",
    "read_vocabulary",
    "resolve_vocabulary",
    "vocabulary_info",
    "write_vocabulary",
]
