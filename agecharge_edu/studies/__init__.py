"""Studies: the experiments built on :func:`agecharge_edu.charging.charge` (the Pareto
sweep, the paper's figures, the gap split, robustness, lifetime, discretisation)."""
