"""Exact optima, lower bounds and peer baselines of the multi-robot open-path TSP."""
