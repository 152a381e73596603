import numpy as np
import pytest

from agecharge_edu.dfn import DFN
from agecharge_edu.mesh import PYBAMM_MESH


@pytest.fixture(scope="session")
def plant():
    """The plant at its reduced default mesh (Chen2020 cell)."""
    return DFN()


@pytest.fixture(scope="session")
def plant_pybamm_mesh():
    return DFN(mesh=PYBAMM_MESH)


def dynamic_profile():
    """Charging, rest, discharge pulses and a tail: 2,700 one-second steps [A]."""
    return np.concatenate(
        [
            np.full(600, 5.0),
            np.zeros(300),
            np.full(120, -5.0),
            np.full(900, 7.5),
            np.zeros(120),
            np.full(60, -10.0),
            np.full(600, 2.5),
        ]
    )


def rmse(a, b):
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))
