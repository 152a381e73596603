"""The surrogate's own temperature: a first-order heat balance on its current and voltage.

The cell is one temperature ``T``, as in the thermal plant
(:class:`agecharge_edu.plant.thermal.LumpedThermal`), heated by an estimate of its heat
from what the surrogate knows, the current ``I`` (+ charging), the terminal voltage
``V`` and the SOC ``s``:

.. math::

   C \\frac{dT}{dt} = \\hat Q - G (T - T_{amb}), \\qquad
   \\hat Q = I (V - U(s)) - \\frac{dE}{dt}, \\qquad
   \\tau_E \\frac{dE}{dt} = \\kappa I^2 - E.

``I (V - U(s))`` is the electrical power beyond the open-circuit voltage ``U(s)`` (the
surrogate's rest voltage ``h_V(s)``): the heat of Bernardi et al. (1985, J. Electrochem.
Soc. 132, 5) without its reversible part (Chen2020's ``dU/dT = 0``). The DFN stores part
of that power, for minutes, in its concentration gradients and gives it back as heat when
they relax (after the current falls); ``E`` is that store, a lag of ``kappa I^2``.

Discretised as the plant (1-s steps, implicit Euler, the heat of step ``k`` that of its
end)::

    T_{k+1} = (C/dt T_k + Q_k + G T_amb) / (C/dt + G)                     # eq. (1)
    Q_k     = I_k (V_k(T_k) - U(s_{k+1})) - (E_{k+1} - E_k) / dt          # eq. (2)
    E_{k+1} = a E_k + (1 - a) kappa I_k^2,   a = exp(-dt / tau_E)         # eq. (3)

``V_k`` is the voltage at the end of step ``k``, measured or predicted. A surrogate
predicts it at a fixed temperature, and the cell warms during a charge: so the voltage
may be given at several temperatures (the local models of a
:class:`~agecharge_edu.surrogate.thermal.ThermalSurrogate`, one row each), and eq. (2)
then reads it at ``T_k``, linear in ``1/T`` between neighbouring rows (linearly
extrapolated beyond the end rows), as the surrogate blends its models.

Identification (:func:`identify_heat_model`) is least squares on one thermal-DFN run,
for one cooling setting: the heat capacity ``C`` is the cell's (known), the conductance
``G``, ``kappa`` and ``tau_E`` are fitted (``C`` too with ``fit_capacity``). Three
profiles, each with its own use: :func:`heat_identification_profile` (fitting),
:func:`~agecharge_edu.surrogate.model.validation_profile` (validation, the back-off's
error range) and :func:`heat_heldout_profile` (used for no fitting nor selection).
"""

from __future__ import annotations

import hashlib
import math
import os
from bisect import bisect_left
from dataclasses import dataclass, field, replace
from numbers import Real

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar, nnls
from scipy.signal import lfilter

from agecharge_edu._version import __version__
from agecharge_edu.config import deterministic
from agecharge_edu.metrics import rmse
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.thermal import TEMPERATURE_RANGE_K, LumpedThermal
from agecharge_edu.storage import atomic_write, cache_dir, load_npz, read_cached, record_version
from agecharge_edu.surrogate.identification import cell_functions, identify
from agecharge_edu.surrogate.model import Surrogate, validation_profile
from agecharge_edu.surrogate.scheduled import run_experiments
from agecharge_edu.surrogate.thermal import ThermalSurrogate, thermal_surrogate
from agecharge_edu.surrogate.validation import stored_error_range

__all__ = [
    "VOLTAGE_GRID_C",
    "HeatModel",
    "HeatValidation",
    "cached_heat_error_range",
    "heat_heldout_profile",
    "heat_identification_profile",
    "identify_heat_model",
    "validate_heat_model",
]

#: The grid of the default voltage rows [°C]: ``thermal.TEMPERATURES_C`` and 55 °C, so
#: that a cell warming past 40 °C is read between rows, not beyond them.
VOLTAGE_GRID_C = (0.0, 10.0, 25.0, 40.0, 55.0)
_CACHE_FORMAT = 2
#: The identified parameters, in the order of the cache's ``params``.
_PARAMS = ("heat_capacity_J_K", "conductance_W_K", "storage_J_A2", "storage_time_s")
#: The range the storage time constant ``tau_E`` is searched in [s].
_TAU_RANGE_S = (20.0, 3000.0)


def _check_positive(name: str, value, zero_ok: bool = False) -> float:
    ok = isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)
    if not (ok and (value >= 0 if zero_ok else value > 0)):
        bound = ">= 0" if zero_ok else "> 0"
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}")
    return float(value)


def _check_kelvin(name: str, value) -> float:
    lo, hi = TEMPERATURE_RANGE_K
    ok = isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)
    if not (ok and lo <= value <= hi):
        raise ValueError(f"{name} must be a temperature in [{lo}, {hi}] K, got {value!r}")
    return float(value)


def _check_series(name: str, value, length: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=float) if not isinstance(value, str) else None
    if arr is None or arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a non-empty 1-D array of finite numbers")
    if length is not None and arr.size != length:
        raise ValueError(f"{name} must have {length} entries (one per step), got {arr.size}")
    return arr


@dataclass(frozen=True, eq=False)
class HeatModel:
    """The first-order heat balance of eqs. (1)-(3) (module docstring).

    Attributes
    ----------
    heat_capacity_J_K : float
        ``C`` [J/K].
    conductance_W_K : float
        ``G`` [W/K], the heat lost per kelvin above the ambient.
    storage_J_A2 : float
        ``kappa`` [J/A^2]: the energy the cell stores at a steady current ``I`` is
        ``kappa I^2``.
    storage_time_s : float
        ``tau_E`` [s].
    soc_grid, ocv_V : ndarray
        The open-circuit voltage ``U(s)`` at the SOC points (the surrogate's ``h_V``).
    capacity_Ah : float
        ``C_b`` of the Coulomb count [A h].
    ambient_K : float
        The ambient it was identified at [K] (:meth:`predict`'s default).
    dt : float
        Step [s].
    description : str
        The setting it was identified on.
    """

    heat_capacity_J_K: float
    conductance_W_K: float
    storage_J_A2: float
    storage_time_s: float
    soc_grid: np.ndarray
    ocv_V: np.ndarray
    capacity_Ah: float
    ambient_K: float
    dt: float = 1.0
    description: str = ""
    _ocv: CubicSpline = field(init=False, repr=False)

    def __post_init__(self):
        _check_positive("heat_capacity_J_K", self.heat_capacity_J_K)
        _check_positive("conductance_W_K", self.conductance_W_K, zero_ok=True)
        _check_positive("storage_J_A2", self.storage_J_A2, zero_ok=True)
        _check_positive("storage_time_s", self.storage_time_s)
        _check_positive("capacity_Ah", self.capacity_Ah)
        _check_positive("dt", self.dt)
        _check_kelvin("ambient_K", self.ambient_K)
        soc, ocv = np.asarray(self.soc_grid, float), np.asarray(self.ocv_V, float)
        if soc.ndim != 1 or soc.size < 2 or ocv.shape != soc.shape or np.any(np.diff(soc) <= 0):
            raise ValueError("soc_grid must be increasing and ocv_V of its shape (two or more)")
        object.__setattr__(self, "_ocv", CubicSpline(soc, ocv))

    @classmethod
    def from_surrogate(cls, surrogate: Surrogate, ambient_K: float, **params) -> HeatModel:
        """A heat model on ``surrogate``'s open-circuit voltage ``h_V(s)`` and capacity.

        Parameters
        ----------
        surrogate : Surrogate
        ambient_K : float
        **params
            ``heat_capacity_J_K``, ``conductance_W_K``, ``storage_J_A2``,
            ``storage_time_s`` and optionally ``description``.

        Returns
        -------
        HeatModel
        """
        if not isinstance(surrogate, Surrogate):
            raise ValueError(f"surrogate must be a Surrogate, got {type(surrogate).__name__}")
        return cls(
            soc_grid=np.asarray(surrogate.soc_grid, float),
            ocv_V=np.asarray(surrogate.h_grid, float)[:, 0],
            capacity_Ah=float(surrogate.capacity_Ah),
            ambient_K=ambient_K,
            dt=float(surrogate.dt),
            **params,
        )

    def ocv(self, soc, order: int = 0):
        """``U(s)`` [V], or its ``order``-th derivative."""
        return self._ocv(np.asarray(soc, dtype=float), order)

    def end_soc(self, current, soc0: float) -> np.ndarray:
        """``s_{k+1}``, the SOC at the end of each step (eq. 9) [-]."""
        return soc0 + np.cumsum(current) * self.dt / (self.capacity_Ah * 3600.0)

    def storage(self, current, storage0: float = 0.0) -> np.ndarray:
        """``E_0 .. E_N`` of eq. (3) [J] after the currents ``I_0 .. I_{N-1}`` from ``E_0``
        ``storage0`` (0 from rest): the energy stored in the gradients."""
        cur = _check_series("current", current)
        a = math.exp(-self.dt / self.storage_time_s)
        drive = (1.0 - a) * self.storage_J_A2 * cur**2
        rest, _ = lfilter([1.0], [1.0, -a], drive, zi=[a * float(storage0)])  # eq. (3)
        return np.concatenate([[float(storage0)], rest])

    def _inputs(self, T0, current, voltage, soc0, ambient_K, voltage_temperatures_K, storage0):
        T0 = _check_kelvin("T0", T0)
        _check_positive("storage0", storage0, zero_ok=True)
        ambient = self.ambient_K if ambient_K is None else _check_kelvin("ambient_K", ambient_K)
        cur = _check_series("current", current)
        volt = np.asarray(voltage, dtype=float)
        volt = volt[None] if volt.ndim == 1 else volt
        if volt.ndim != 2 or volt.shape[1] != cur.size or not np.all(np.isfinite(volt)):
            raise ValueError(f"voltage must be finite, of shape (N,) or (n_T, N), N = {cur.size}")
        given = voltage_temperatures_K
        temps = np.array([T0]) if given is None else np.atleast_1d(np.asarray(given, float))
        if temps.shape != (volt.shape[0],) or not np.all(np.isfinite(temps) & (temps > 0)):
            raise ValueError(
                f"voltage_temperatures_K must hold one temperature [K] per voltage row "
                f"({volt.shape[0]}; None for one row at the cell's temperature), got {given!r}"
            )
        if np.any(np.diff(temps) <= 0):
            raise ValueError(f"voltage_temperatures_K must be increasing, got {given!r}")
        s0 = _check_positive("soc0", soc0, zero_ok=True)
        return T0, ambient, cur, volt, temps, s0

    def _run(self, T0, current, voltage, soc0, ambient_K, temps, storage0, slopes=None):
        """Eqs. (1)-(3) forward; with ``slopes = (dI/du, dV/du)`` also ``dT/du``."""
        if temps.size == 1:  # one row: a second, equal one (the weight then moves nothing)
            voltage, temps = np.vstack([voltage, voltage]), np.array([temps[0], temps[0] + 1])
            slopes = None if slopes is None else (slopes[0], np.concatenate([slopes[1]] * 2))
        c, g, n = self.heat_capacity_J_K / self.dt, self.conductance_W_K, current.size
        end_soc = self.end_soc(current, soc0)
        ocv = self.ocv(end_soc)
        store = np.diff(self.storage(current, storage0)) / self.dt
        inv = 1.0 / temps
        neg, top, rows = (-inv).tolist(), temps.size - 2, voltage.tolist()  # -1/T increasing
        cur, U, S = current.tolist(), ocv.tolist(), store.tolist()
        T, js, ws = [float(T0)], [0] * n, [0.0] * n
        for k in range(n):  # python floats: sequential, as eq. (2) reads the voltage at T_k
            x = 1.0 / T[k]
            j = min(max(bisect_left(neg, -x) - 1, 0), top)
            w = (x + neg[j]) / (neg[j] - neg[j + 1])  # linear in 1/T, extrapolated at the ends
            v = rows[j][k] + w * (rows[j + 1][k] - rows[j][k])
            q = cur[k] * (v - U[k]) - S[k]  # eq. (2)
            T.append((c * T[k] + q + g * ambient_K) / (c + g))  # eq. (1)
            js[k], ws[k] = j, w
        T = np.array(T)
        if slopes is None:
            return T
        dI, dV = slopes
        k, j, w = np.arange(n), np.array(js), np.array(ws)
        V0, V1 = voltage[j, k], voltage[j + 1, k]
        dvdT = -(V1 - V0) / (T[:-1] ** 2 * (inv[j + 1] - inv[j]))
        dv = (1.0 - w)[:, None] * dV[j, k] + w[:, None] * dV[j + 1, k]
        ds = np.cumsum(dI, axis=0) * self.dt / (self.capacity_Ah * 3600.0)
        a = math.exp(-self.dt / self.storage_time_s)
        drive = current[:, None] * dI
        dE = lfilter([2.0 * (1.0 - a) * self.storage_J_A2], [1.0, -a], drive, axis=0)
        dE_step = np.diff(dE, axis=0, prepend=0.0)  # d(E_{k+1} - E_k)/du
        excess = (V0 + w * (V1 - V0) - ocv)[:, None]
        docv = self.ocv(end_soc, 1)[:, None]
        b = (dI * excess + current[:, None] * (dv - docv * ds) - dE_step / self.dt) / (c + g)
        # dT_{k+1} = a_k dT_k + b_k, a_k = (c + I_k dV/dT) / (c + g): products and sums
        gain = np.cumprod((c + current * dvdT) / (c + g))[:, None]
        return T, np.vstack([np.zeros((1, dI.shape[1])), gain * np.cumsum(b / gain, axis=0)])

    def predict(
        self,
        T0: float,
        current,
        voltage,
        soc0: float,
        ambient_K: float | None = None,
        voltage_temperatures_K=None,
        storage0: float = 0.0,
    ) -> np.ndarray:
        """The temperature along a current plan, eqs. (1)-(3) [K].

        Parameters
        ----------
        T0 : float
            The temperature at the start [K].
        current : array_like, (N,)
            ``I_k`` [A], + charging, held over step ``k``.
        voltage : array_like, (N,) or (n_T, N)
            The voltage at the end of each step [V]: measured, or predicted at the
            temperatures ``voltage_temperatures_K`` (one row each).
        soc0 : float
            The SOC at the start.
        ambient_K : float, optional
            Default :attr:`ambient_K`.
        voltage_temperatures_K : array_like, optional
            Increasing, one per voltage row; None: one row, at the cell's temperature
            (a single row is read as it is, whatever its temperature).
        storage0 : float
            ``E_0`` [J] (:meth:`storage` of the currents so far; 0 from rest).

        Returns
        -------
        ndarray, (N+1,)
            ``T_0 .. T_N``.
        """
        T0, amb, cur, volt, temps, s0 = self._inputs(
            T0, current, voltage, soc0, ambient_K, voltage_temperatures_K, storage0
        )
        return self._run(T0, cur, volt, s0, amb, temps, float(storage0))

    def jacobian(
        self,
        T0: float,
        current,
        voltage,
        soc0: float,
        ambient_K: float | None = None,
        voltage_temperatures_K=None,
        storage0: float = 0.0,
        *,
        current_slope=None,
        voltage_slope=None,
    ) -> np.ndarray:
        """``dT/du`` of :meth:`predict` for a plan ``u`` (a linearised temperature bound).

        ``current_slope = dI/du`` and ``voltage_slope = dV/du`` (the surrogate's
        linearised voltage); by default ``u`` is the current itself, the voltage held.

        Parameters
        ----------
        T0, current, voltage, soc0, ambient_K, voltage_temperatures_K, storage0
            As :meth:`predict`.
        current_slope : array_like, (N, m), optional
            Default the identity (``m = N``).
        voltage_slope : array_like, (N, m) or (n_T, N, m), optional
            One per voltage row; default zero.

        Returns
        -------
        ndarray, (N+1, m)
            ``dT_k/du``; its first row is zero.
        """
        T0, amb, cur, volt, temps, s0 = self._inputs(
            T0, current, voltage, soc0, ambient_K, voltage_temperatures_K, storage0
        )
        n = cur.size
        dI = np.eye(n) if current_slope is None else np.asarray(current_slope, dtype=float)
        if dI.ndim != 2 or dI.shape[0] != n or not np.all(np.isfinite(dI)):
            raise ValueError(f"current_slope must be a finite (N, m) array with N = {n}")
        m = dI.shape[1]
        if voltage_slope is None:
            dV = np.zeros((volt.shape[0], n, m))
        else:
            dV = np.asarray(voltage_slope, dtype=float)
            dV = dV[None] if dV.ndim == 2 else dV
            if dV.shape != (volt.shape[0], n, m) or not np.all(np.isfinite(dV)):
                raise ValueError(f"voltage_slope must be finite, (N, m) or {(volt.shape[0], n, m)}")
        return self._run(T0, cur, volt, s0, amb, temps, float(storage0), (dI, dV))[1]


# ----------------------------------------------------------------------
# The profiles
# ----------------------------------------------------------------------
def heat_identification_profile(plant: DFN, seed: int = 0, top_c: float = 1.2):
    """The heat model's identification input: a seeded charging staircase with rests.

    From rest at SOC 0.1 to 0.9, levels held 60-600 s (the thermal time scales), one in
    four a rest (the cooling alone), else uniform from 0.1C to ``top_c``.

    Parameters
    ----------
    plant : DFN
    seed : int
    top_c : float
        The largest level [C-rate], in (0.1, 3].

    Returns
    -------
    soc0 : float
    current : ndarray
        One current per 1-s step [A].
    """
    if not (isinstance(top_c, Real) and 0.1 < top_c <= 3.0):
        raise ValueError(f"top_c must be a C-rate in (0.1, 3], got {top_c!r}")
    rng = np.random.default_rng(seed)
    c_nom, cap_As = plant.cell.nominal_capacity_Ah, plant.capacity_Ah * 3600.0
    soc, out = 0.1, []
    while soc < 0.9:
        steps = int(rng.integers(60, 601))
        level = 0.0 if rng.random() < 0.25 else float(rng.uniform(0.1, top_c)) * c_nom
        if level > 0:
            steps = min(steps, int(np.ceil((0.9 - soc) * cap_As / level)))
        out.append(np.full(steps, level))
        soc += level * steps / cap_As
    return 0.1, np.concatenate(out)


def heat_heldout_profile(plant: DFN) -> np.ndarray:
    """The held-out profile (no fitting, no selection): 1C, a 10-min rest, 0.7C.

    From SOC 0.2: 1C for 0.35 of the capacity, a 600-s rest, then 0.7C to SOC 0.9.

    Parameters
    ----------
    plant : DFN

    Returns
    -------
    ndarray
        One current per 1-s step [A].
    """
    c_nom, cap_As = plant.cell.nominal_capacity_Ah, plant.capacity_Ah * 3600.0
    first, second = (int(round(0.35 * cap_As / (r * c_nom))) for r in (1.0, 0.7))
    return np.concatenate([np.full(first, c_nom), np.zeros(600), np.full(second, 0.7 * c_nom)])


# ----------------------------------------------------------------------
# Identification
# ----------------------------------------------------------------------
def _thermal_plant(thermal, cell=None, mesh=None) -> DFN:
    """A fresh thermal DFN (a plant that has run holds its cell at its last temperature)."""
    if not isinstance(thermal, LumpedThermal):
        raise ValueError(f"thermal must be a LumpedThermal, got {type(thermal).__name__}")
    return DFN(cell, mesh, thermal=thermal)


def fit_heat_balance(
    current, voltage, temperature, soc0: float, like: HeatModel, fit_capacity: bool = False
) -> HeatModel:
    """Least squares of eqs. (1)-(3) on one run: ``G``, ``kappa``, ``tau_E`` (and ``C``).

    The equation error of eq. (1) in watts, linear in ``(C, G, kappa)`` (non-negative
    least squares) for each ``tau_E``; ``tau_E`` by a bounded search in its logarithm.

    Parameters
    ----------
    current, voltage : array_like, (N,)
        ``I_k`` [A] and the voltage at the end of each step [V].
    temperature : array_like, (N+1,)
        ``T_0 .. T_N`` [K].
    soc0 : float
    like : HeatModel
        Its ``U(s)``, capacity, step and ambient (the run's) are kept, and its ``C``
        unless ``fit_capacity``.
    fit_capacity : bool

    Returns
    -------
    HeatModel
        ``like`` with the fitted parameters.
    """
    cur = _check_series("current", current)
    volt = _check_series("voltage", voltage, cur.size)
    temp = _check_series("temperature", temperature, cur.size + 1)
    if not isinstance(like, HeatModel):
        raise ValueError(f"like must be a HeatModel, got {type(like).__name__}")
    if not isinstance(fit_capacity, bool):
        raise ValueError(f"fit_capacity must be True or False, got {fit_capacity!r}")
    power = cur * (volt - like.ocv(like.end_soc(cur, _check_positive("soc0", soc0, True))))
    heating = np.column_stack([np.diff(temp) / like.dt, temp[1:] - like.ambient_K])
    C = like.heat_capacity_J_K

    def solve(log_tau):
        unit = replace(like, storage_J_A2=1.0, storage_time_s=math.exp(log_tau))
        A = np.column_stack([heating, np.diff(unit.storage(cur)) / like.dt])  # [C, G, kappa]
        x, res = nnls(A, power) if fit_capacity else nnls(A[:, 1:], power - C * A[:, 0])
        return (x if fit_capacity else np.concatenate([[C], x])), res

    bounds = tuple(math.log(t) for t in _TAU_RANGE_S)
    found = minimize_scalar(
        lambda lt: solve(lt)[1], bounds=bounds, method="bounded", options={"xatol": 1e-7}
    )
    (C, G, kappa), _ = solve(found.x)
    return replace(
        like,
        heat_capacity_J_K=float(C),
        conductance_W_K=float(G),
        storage_J_A2=float(kappa),
        storage_time_s=float(math.exp(found.x)),
    )


def _heat_key(plant: DFN, surrogate: Surrogate, seed, top_c, fit_capacity) -> str:
    text = repr(
        (
            plant.thermal,
            plant.cell,
            cell_functions(plant.cell),
            plant.mesh,
            plant.kernel,
            surrogate.fingerprint,
            int(seed),
            float(top_c),
            bool(fit_capacity),
            _CACHE_FORMAT,
            __version__,
        )
    )
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _stored_problem(arrays: dict):
    """Why a stored heat model is not one (its four parameters, finite), or None."""
    p = arrays.get("params")
    if p is None or np.shape(p) != (4,) or np.asarray(p).dtype.kind != "f":
        return "it lacks the float array params of shape (4,)"
    if not (np.all(np.isfinite(p)) and p[0] > 0 and p[3] > 0 and p[1] >= 0 and p[2] >= 0):
        return "its params are not finite numbers in range"
    return None


@deterministic
def identify_heat_model(
    thermal,
    surrogate: Surrogate | None = None,
    seed: int = 0,
    top_c: float = 1.2,
    fit_capacity: bool = False,
    cache: bool = True,
    mesh=None,
) -> HeatModel:
    """Identify the heat balance of eqs. (1)-(3) on the thermal DFN, for one cooling setting.

    The plant runs :func:`heat_identification_profile` from rest at its ambient; its
    current, voltage and temperature are fitted by ``fit_heat_balance``. The heat
    capacity is the cell's (``LumpedThermal.heat_capacity_J_K``: the cell's mass and
    heat capacity are the cell's, whatever it is mounted in); the conductance, which is
    the installation's, is identified.

    Parameters
    ----------
    thermal : LumpedThermal
        The cooling setting: the plant is ``DFN(thermal=thermal, mesh=mesh)``.
    surrogate : Surrogate, optional
        Whose ``h_V(s)`` is ``U(s)``; default ``identify(DFN())``.
    seed : int
        Seed of the identification profile.
    top_c : float
        Its largest current [C-rate].
    fit_capacity : bool
        Identify ``C`` too.
    cache : bool
        Reuse (or store) the result in :func:`agecharge_edu.storage.cache_dir`.
    mesh : Mesh, optional
        The plant's mesh; default the reduced default mesh.

    Returns
    -------
    HeatModel
    """
    plant = _thermal_plant(thermal, mesh=mesh)
    th = plant.thermal
    if not isinstance(fit_capacity, bool):
        raise ValueError(f"fit_capacity must be True or False, got {fit_capacity!r}")
    if not (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    surrogate = identify(DFN(plant.cell, plant.mesh)) if surrogate is None else surrogate
    if not isinstance(surrogate, Surrogate):
        raise ValueError(f"surrogate must be a Surrogate, got {type(surrogate).__name__}")
    soc0, current = heat_identification_profile(plant, seed, top_c)
    description = (
        f"ambient {th.ambient_K - 273.15:g} °C, h {th.h_W_m2K:g} W/(m^2 K), seed {seed}"
        + (", C fitted" if fit_capacity else "")
    )
    path = os.path.join(
        cache_dir(), f"surrogate-heat-{_heat_key(plant, surrogate, seed, top_c, fit_capacity)}.npz"
    )
    if cache:
        stored = read_cached(path, load_npz, _stored_problem)
        if stored is not None:
            values = dict(zip(_PARAMS, map(float, stored["params"]), strict=True))
            return HeatModel.from_surrogate(
                surrogate, th.ambient_K, description=description, **values
            )
    _, (current,), (traj,) = run_experiments(plant, [soc0], [current], surrogate.dt)
    like = HeatModel.from_surrogate(
        surrogate,
        th.ambient_K,
        heat_capacity_J_K=th.heat_capacity_J_K,
        conductance_W_K=th.conductance_W_K,
        storage_J_A2=0.0,
        storage_time_s=300.0,
        description=description,
    )
    model = fit_heat_balance(
        current, traj.voltage[1:], traj.temperature_K, soc0, like, fit_capacity
    )
    if cache:
        params = [getattr(model, n) for n in _PARAMS]
        atomic_write(path, lambda tmp: np.savez(tmp, params=np.array(params)), suffix=".tmp.npz")
        record_version(path)
    return model


# ----------------------------------------------------------------------
# Validation
# ----------------------------------------------------------------------
def voltage_rows(surrogates, current, soc0: float):
    """The surrogate's voltage predictions for :meth:`HeatModel.predict`, one row each.

    Parameters
    ----------
    surrogates : ThermalSurrogate or Surrogate
        A thermal surrogate: its local models at its grid temperatures; a surrogate:
        its own prediction at its ``temperature_K``.
    current : array_like, (N,)
    soc0 : float

    Returns
    -------
    voltage : ndarray, (n_T, N)
        The voltage at the end of each step [V].
    temperatures_K : ndarray, (n_T,)
    """
    if isinstance(surrogates, ThermalSurrogate):
        temps = surrogates.temperatures_K
        models = [surrogates.local(T) for T in temps]
    elif isinstance(surrogates, Surrogate):
        if surrogates.temperature_K is None:
            raise ValueError("surrogates: this Surrogate does not name its temperature_K")
        temps, models = (surrogates.temperature_K,), [surrogates]
    else:
        raise ValueError(
            f"surrogates must be a ThermalSurrogate or a Surrogate, got {type(surrogates).__name__}"
        )
    rows = np.array([m.simulate(current, soc0).voltage[1:] for m in models])
    return rows, np.array(temps, dtype=float)


@dataclass(frozen=True, eq=False)
class HeatValidation:
    """The heat model against the thermal DFN on one current profile.

    Attributes
    ----------
    time_s : ndarray, (N+1,)
    dfn_K : ndarray, (N+1,)
        The plant's temperature.
    predicted_K : ndarray, (N+1,)
        The heat model's, on the surrogate's predicted voltage (``voltage_rows``).
    measured_voltage_K : ndarray, (N+1,)
        The heat model's on the plant's own (measured) voltage.
    """

    time_s: np.ndarray
    dfn_K: np.ndarray
    predicted_K: np.ndarray
    measured_voltage_K: np.ndarray

    @property
    def rmse_K(self) -> float:
        """The RMSE of the prediction on the surrogate's voltage [K]."""
        return rmse(self.predicted_K, self.dfn_K)

    @property
    def rmse_measured_voltage_K(self) -> float:
        """The RMSE of the prediction on the measured voltage [K]."""
        return rmse(self.measured_voltage_K, self.dfn_K)

    @property
    def peak_error_K(self) -> float:
        """The predicted peak temperature less the plant's [K]."""
        return float(np.max(self.predicted_K) - np.max(self.dfn_K))

    def error_range(self) -> dict:
        """The worst errors both ways, as the other outputs' (``backoff_from``'s input).

        Returns
        -------
        dict
            ``{"temperature_K": (over, under)}``: ``max(T_DFN - T_pred)`` and
            ``max(T_pred - T_DFN)``.
        """
        err = self.dfn_K[1:] - self.predicted_K[1:]
        return {"temperature_K": (float(np.max(err)), float(np.max(-err)))}


@deterministic
def validate_heat_model(
    model: HeatModel,
    thermal,
    current=None,
    soc0: float = 0.2,
    surrogates=None,
    mesh=None,
) -> HeatValidation:
    """Compare ``model`` with the thermal DFN on ``current`` (default the 100-min profile).

    The prediction runs open loop from the plant's starting temperature, on the
    voltage that ``surrogates`` predict (``voltage_rows``), read at the predicted
    temperature.

    Parameters
    ----------
    model : HeatModel
    thermal : LumpedThermal
        The cooling setting: the plant is ``DFN(thermal=thermal, mesh=mesh)``.
    current : array_like, optional
        Default :func:`~agecharge_edu.surrogate.model.validation_profile`.
    soc0 : float
    surrogates : ThermalSurrogate or Surrogate, optional
        Default ``thermal_surrogate`` of the plant on :data:`VOLTAGE_GRID_C`.
    mesh : Mesh, optional
        The plant's mesh.

    Returns
    -------
    HeatValidation
    """
    if not isinstance(model, HeatModel):
        raise ValueError(f"model must be a HeatModel, got {type(model).__name__}")
    plant = _thermal_plant(thermal, mesh=mesh)
    current = validation_profile(plant, model.dt) if current is None else current
    current = _check_series("current", current)
    surrogates = _default_surrogates(plant) if surrogates is None else surrogates
    traj = plant.simulate(current, dt=model.dt, soc0=soc0)
    rows, temps = voltage_rows(surrogates, current, soc0)
    T0, ambient = float(traj.temperature_K[0]), plant.thermal.ambient_K
    return HeatValidation(
        time_s=traj.time,
        dfn_K=traj.temperature_K,
        predicted_K=model.predict(T0, current, rows, soc0, ambient, temps),
        measured_voltage_K=model.predict(T0, current, traj.voltage[1:], soc0, ambient),
    )


def _default_surrogates(plant: DFN) -> ThermalSurrogate:
    """The thermal surrogate on :data:`VOLTAGE_GRID_C` of a fresh plant (before it runs)."""
    return thermal_surrogate(DFN(plant.cell, plant.mesh), VOLTAGE_GRID_C)


def cached_heat_error_range(model: HeatModel, thermal, surrogates=None, mesh=None) -> dict:
    """:meth:`HeatValidation.error_range` on the validation profile, cached on disk.

    In ``<cache>/validation`` (as the other outputs' ranges).

    Parameters
    ----------
    model : HeatModel
    thermal : LumpedThermal
    surrogates : ThermalSurrogate or Surrogate, optional
        As :func:`validate_heat_model`.
    mesh : Mesh, optional

    Returns
    -------
    dict
        ``{"temperature_K": (over, under)}``.
    """
    plant = _thermal_plant(thermal, mesh=mesh)
    surrogates = _default_surrogates(plant) if surrogates is None else surrogates
    if isinstance(surrogates, ThermalSurrogate):
        who = [surrogates.local(T).fingerprint for T in surrogates.temperatures_K]
    else:
        if not isinstance(surrogates, Surrogate):
            raise ValueError(
                "surrogates must be a ThermalSurrogate or a Surrogate, got "
                f"{type(surrogates).__name__}"
            )
        who = surrogates.fingerprint
    fields_ = [getattr(model, n) for n in (*_PARAMS, "ambient_K", "capacity_Ah", "dt")]
    fields_.append(hashlib.sha256(np.asarray(model.ocv_V, float).tobytes()).hexdigest())
    text = repr((fields_, plant.thermal, plant.cell, plant.mesh, plant.kernel, who, __version__))
    key = hashlib.sha256(text.encode()).hexdigest()[:20]
    return stored_error_range(
        key,
        ("temperature_K",),
        lambda: validate_heat_model(model, thermal, None, 0.2, surrogates, mesh).error_range(),
    )
