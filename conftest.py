"""Repository-level pytest settings: what not to collect as modules."""

collect_ignore_glob = ["notebooks/*.py", "benchmarks/*.py", "build/*"]
