"""The studies a user runs: one simulation, a platform run, sweeps, the reproduction."""
