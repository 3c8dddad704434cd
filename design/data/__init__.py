"""Package data: the embedded default design (a copy of examples/jin2023_uav.toml)."""
