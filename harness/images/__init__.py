"""The systems' container images: building them from the registry's declarations (:mod:`harness.images.build`)."""
