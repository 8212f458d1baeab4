"""Experiments on top of the core: evaluation, statistics, reports, tuning, stress, sweeps."""
