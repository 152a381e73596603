"""Independent references, for tests and comparisons (optional dependencies).

* :mod:`~agecharge_edu.references.pybamm`: PyBaMM's DFN with the same side reaction
  and outputs (needs ``pybamm``);
* :mod:`~agecharge_edu.references.ipopt`: the sampled optimal-control problem solved
  with CasADi and IPOPT (needs ``casadi``).
"""
