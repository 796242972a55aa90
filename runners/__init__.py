"""One adapter per SLAM system, and the registry that names them."""
