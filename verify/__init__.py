"""Plan checks, market invariants, hypothesis strategies and certificates."""
