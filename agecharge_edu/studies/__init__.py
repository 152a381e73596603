"""Studies: the experiments built on :func:`agecharge_edu.charging.charge`.

* :mod:`~agecharge_edu.studies.sweep`: the Pareto sweep (cases, cached runner, tables);
* :mod:`~agecharge_edu.studies.reproduce`: every figure of the paper (``reproduce``);
* :mod:`~agecharge_edu.studies.gap`: a surrogate plan's gap split into its causes;
* :mod:`~agecharge_edu.studies.robustness`: mismatch, sensor and initial-SOC studies;
* :mod:`~agecharge_edu.studies.lifetime`: cycle-ageing projections;
* :mod:`~agecharge_edu.studies.discretisation`: the mesh study and the CC trade-off.
"""
