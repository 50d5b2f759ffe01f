"""The surge plant in the kernel (:mod:`afsmc.models.surge`), batched.

Every depth law flies it unchanged (:mod:`afsmc.sim.plant_contract`): the law commands the
stern plane and reads the depth-plane view x = [w, q, theta, z, x_n], the first five states of
the plant's own state px = [w, q, theta, z, x_n, u]; the propeller command (rpm, or the thrust
of a set without a propeller model) is constant per scenario. Each integration step is one
classical RK4 step of px with the stern plane held and the scenario's constant loads (heave
force, pitch moment, vertical current). ``speed`` is the design speed (the level-flight speed
of the command, which the laws are designed at).

Not on this plant (refused by :func:`surge_batch`): waves, sinusoidal loads, the linear plant's
uncertainty of eq. (5). Per-scenario parameter sets are allowed (each with surge data).
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from ..design.surge_trim import steady_speed, surge_trim
from ..errors import InputError
from ..jit import njit
from ..models import Disturbance
from ..models.surge import (N_SURGE_STATE, S_M, S_VC, S_Z, SURGE_ROW_SIZE, U_STATE,
                            SurgeModel, check_surge_data, surge_rhs, surge_row)
from ..models.nonlinear import C_U
from ..params import VehicleParams
from .plant import rk4_array_finish, rk4_array_stage
from .plant_contract import PlantFunctions, register_plant
from .status import STATUS_BOUND, STATUS_NONFINITE, divergence


class SurgeBatch(NamedTuple):
    """n scenarios of the surge plant (module docstring), as the kernel reads them.

    Parameters
    ----------
    rows : ndarray (n, SURGE_ROW_SIZE)
        Per scenario the row of :func:`afsmc.models.surge.surge_row`: coefficients, the
        propeller or thrust command, the constant loads.
    waves : None
        No waves on this plant (the plant cache's size is read from it).
    """

    rows: np.ndarray
    waves: None = None


def command(model: SurgeModel) -> tuple[float, float]:
    """The (rpm, thrust) command of ``model``: the one given, else the one that holds its
    speed U in level flight (:func:`afsmc.design.surge_trim`); the entry a set does not use is 0.

    Parameters
    ----------
    model : SurgeModel

    Returns
    -------
    (float, float)
        rpm (0 without a propeller model), thrust (N; 0 with one).
    """
    if model.has_propeller:
        rpm = model.rpm if model.rpm is not None else surge_trim(model.params, model.U).rpm
        return float(rpm), 0.0
    T = model.thrust if model.thrust is not None else surge_trim(model.params, model.U).thrust
    return 0.0, float(T)


def operating_speed(model: SurgeModel) -> float:
    """The level-flight speed (m/s) the command of ``model`` holds: U for the default command,
    the steady speed of :func:`afsmc.design.steady_speed` for a given one.

    Parameters
    ----------
    model : SurgeModel

    Returns
    -------
    float
    """
    if model.rpm is None and model.thrust is None:
        return float(model.U)
    rpm, T = command(model)
    kw = dict(rpm=rpm) if model.has_propeller else dict(thrust=T)
    return float(steady_speed(model.params, guess=model.U, **kw).U)


def surge_batch(model: SurgeModel, params: Sequence[VehicleParams],
                disturbances: Sequence[Disturbance]) -> SurgeBatch:
    """The batch of n scenarios (n = ``len(disturbances)``) of ``model`` with per-scenario
    parameter sets ``params``.

    Parameters
    ----------
    model : SurgeModel
        The plant (its command, default the level trim's at its speed, is every scenario's).
    params : sequence of VehicleParams
        One per scenario, each with surge data.
    disturbances : sequence of Disturbance
        One per scenario: constant heave force, pitch moment and vertical current only.

    Returns
    -------
    SurgeBatch

    Raises
    ------
    InputError
        For a disturbance this plant does not model (waves, sinusoidal loads), a set without
        surge data.
    """
    rpm, T = command(model)
    rows = np.zeros((len(disturbances), SURGE_ROW_SIZE))
    for i, (p, d) in enumerate(zip(params, disturbances)):
        if d.waves.Hs > 0 or d.heave_force_amp != 0.0 or d.pitch_moment_amp != 0.0:
            raise InputError("<argument>", "disturbance", "constant loads and a vertical "
                             "current on the surge plant (waves and sinusoidal loads are not "
                             "modelled on it)", repr(d))
        check_surge_data(p)
        if (p.T_nn > 0.0) != model.has_propeller:
            raise InputError("<argument>", f"params[{i}]", "sets of one kind: all with a "
                             "propeller model (T_nn > 0) or all with a thrust command, as "
                             f"the model's '{model.params.name}'", f"'{p.name}'")
        rows[i] = surge_row(p, row_speed(model, p), rpm, T, False,
                            (d.heave_force, d.pitch_moment), d.vertical_current)
    return SurgeBatch(rows)


def row_speed(model: SurgeModel, params: VehicleParams) -> float:
    """The speed (m/s) a scenario of the set ``params`` starts at and its reference is taken
    at: the level-flight speed of the command of ``model`` (:func:`command`) on that set, so
    that it depends on the scenario alone, not on the rest of its batch; U itself for the
    model's own set under its default command.

    Parameters
    ----------
    model : SurgeModel
    params : VehicleParams

    Returns
    -------
    float
    """
    if params is model.params or params == model.params:
        return operating_speed(model)
    rpm, T = command(model)
    kw = dict(rpm=rpm) if model.has_propeller else dict(thrust=T)
    return float(steady_speed(params, guess=model.U, **kw).U)


def initial_state(model: SurgeModel, x0, batch: SurgeBatch) -> np.ndarray:
    """The plant states (n, 6) of depth-plane initial states ``x0`` (n, 5): x0, and u each
    scenario's speed in ``batch`` (:func:`row_speed`).

    Parameters
    ----------
    model : SurgeModel
    x0 : ndarray (n, 5)
    batch : SurgeBatch
        The scenarios' batch (:func:`surge_batch`).

    Returns
    -------
    ndarray (n, 6)
    """
    x0 = np.asarray(x0, dtype=float)
    out = np.zeros((x0.shape[0], N_SURGE_STATE))
    out[:, :5] = x0
    out[:, U_STATE] = batch.rows[:, C_U]
    return out


@njit(forceinline=True)
def _start(p, i, x0, px, x):
    for r in range(N_SURGE_STATE):
        px[r] = x0[r]
    _project(px, x)


@njit(forceinline=True)
def _project(px, x):
    x[0], x[1], x[2], x[3], x[4] = px[0], px[1], px[2], px[3], px[4]


@njit(forceinline=True)
def _advance(t, px, u, dt, p, i, k1, k2, k3, k4, xs, cache):
    """One classical RK4 step of px with the stern plane u and the loads held."""
    row = p.rows[i]
    z_ext, m_ext, v_c = row[S_Z], row[S_M], row[S_VC]
    n = N_SURGE_STATE
    for r in range(n):
        xs[r] = px[r]
    for stage in range(4):                     # the tableau of afsmc.sim.plant: k2 sums
        surge_rhs(xs, u, row, z_ext, m_ext, v_c, k1)
        rk4_array_stage(stage, n, px, xs, k1, k2, dt)
    rk4_array_finish(n, px, k2, dt)


@njit(forceinline=True)
def _diverged(px, x, limits):
    """STATUS_NONFINITE for a non-finite u, STATUS_BOUND for u <= 0 (the hydrodynamics mean
    nothing backwards), else the depth-plane test (:func:`afsmc.sim.status.divergence`)."""
    if not math.isfinite(px[U_STATE]):
        return STATUS_NONFINITE
    if px[U_STATE] <= 0.0:
        return STATUS_BOUND
    return divergence(x, limits)


@njit(forceinline=True)
def _speed(p, i):
    return p.rows[i, C_U]


register_plant(SurgeBatch, PlantFunctions(n_state=N_SURGE_STATE, start=_start,
                                          advance=_advance, project=_project,
                                          diverged=_diverged, speed=_speed))
