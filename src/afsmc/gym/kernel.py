"""The compiled side of :class:`afsmc.gym.DepthEnv`: one compiled call per environment step.

Each step is one call of :func:`fin_step` or :func:`residual_step` over the loop state of a
:class:`afsmc.sim.stepper.PlantStepper` (its vector of named slots ``LS_*``, RK4 work rows,
plant cache and :class:`~afsmc.sim.stepper.LoopArrays`). The residual step runs the
controller's compiled law (:func:`afsmc.control.contract.law_step`, resolved at compile time
from the type of its parameters) and advances the loop in the same call, in the order of the
batch kernel (:func:`afsmc.sim.closed_loop.run_one`): the law takes sample n, its command
(plus the agent's residual) is held for one period, the loop takes sample n + 1. The law is
evaluated as soon as its sample is taken, so that the observation can show its command.

The call writes the observation into a preallocated float32 vector (slots ``O_*``) and the
flown command into a float64 side vector (slots ``X_*``), and returns the step's cost (the
reward's running part, weights in slots ``RW_*``).

Python reaches the compiled steps through :func:`entry_point`: numba's dispatcher types every
argument on every call (several microseconds for the loop's nested NamedTuples), so the
environment resolves the compiled overload once per episode and calls it directly.
"""
from __future__ import annotations

import math

import numpy as np

from ..control.contract import INFO_SIZE, law_step
from ..jit import njit
from ..sim.closed_loop import O_INFO, O_STATE, STATUS_NONFINITE, STATUS_OK
from ..sim.stepper import (LS_DELTA, LS_K, LS_MEAS, LS_STATUS, LS_T_END, LS_THETA_REF, LS_X,
                           LS_Z_REF, loop_advance, loop_reset)

#: The observation's entries, in order: the measured state (what the sensors hold), the
#: references, the fin angle after the last period, and (residual mode) the controller's
#: command for the coming period.
OBS_FIN = ("w", "q", "theta", "z", "z_ref", "theta_ref", "fin")
OBS_RESIDUAL = OBS_FIN + ("u_controller",)
O_W, O_Q, O_THETA, O_Z, O_Z_REF, O_THETA_REF, O_FIN, O_U_CTRL = range(len(OBS_RESIDUAL))
N_MEAS = 4

#: The terms of the step cost (reward weights), in the order of the weight vector.
REWARD_TERMS = ("depth", "pitch", "fin", "fin_rate", "action")
RW_DEPTH, RW_PITCH, RW_FIN, RW_FIN_RATE, RW_ACTION = range(len(REWARD_TERMS))

#: The side outputs (float64): the controller's command for the coming period (residual
#: mode), the command flown over the last period, the action after clipping.
X_U_CTRL, X_U_CMD, X_ACTION = range(3)
N_EXTRA = 3

#: Largest magnitude written into the float32 observation (beyond: float32 infinity).
F32_MAX = float(np.finfo(np.float32).max)

#: State rows of the loop vector: [w, q, theta, z, x_n].
S_THETA, S_Z = 2, 3


@njit(forceinline=True)
def _obs_value(v):
    """``v`` as a finite float32 value: 0 for NaN, clipped to the float32 range."""
    if math.isnan(v):
        return 0.0
    return min(max(v, -F32_MAX), F32_MAX)


@njit(forceinline=True)
def _clip(v, limit):
    """``v`` clipped to [-limit, limit]; a non-finite ``v`` is left as it is (the loop
    reports it as a divergence)."""
    if not math.isfinite(v):
        return v
    return min(max(v, -limit), limit)


@njit(forceinline=True)
def _observe(ls, obs, u_ctrl):
    """Write the observation (slots ``O_*``) of the loop's current sample."""
    for c in range(N_MEAS):
        obs[O_W + c] = _obs_value(ls[LS_MEAS + c])
    obs[O_Z_REF] = _obs_value(ls[LS_Z_REF])
    obs[O_THETA_REF] = _obs_value(ls[LS_THETA_REF])
    obs[O_FIN] = _obs_value(ls[LS_DELTA])
    if obs.shape[0] > O_U_CTRL:
        obs[O_U_CTRL] = _obs_value(u_ctrl)


@njit(forceinline=True)
def _cost(ls, w, delta_prev, action, period):
    """The step cost: depth and pitch errors of the true state against the references of the
    new sample, fin angle, fin rate over the period, action (weights ``RW_*``)."""
    e_z = ls[LS_X + S_Z] - ls[LS_Z_REF]
    e_th = ls[LS_X + S_THETA] - ls[LS_THETA_REF]
    delta = ls[LS_DELTA]
    rate = (delta - delta_prev) / period
    return (w[RW_DEPTH] * e_z * e_z + w[RW_PITCH] * e_th * e_th + w[RW_FIN] * delta * delta
            + w[RW_FIN_RATE] * rate * rate + w[RW_ACTION] * action * action)


@njit
def fin_reset(ls, work, pcache, a, x0, obs, extra):
    """Start the loop at ``x0`` (t = 0, fin at 0, first sample taken) and observe."""
    loop_reset(ls, work, pcache, a, x0)
    extra[:] = 0.0
    _observe(ls, obs, 0.0)


@njit
def fin_step(ls, work, pcache, a, w, obs, extra, limit, action):
    """Fly one controller period with the fin command ``action`` (rad, clipped to
    +-``limit``); observe; return the step cost (the status is in ``ls[LS_STATUS]``)."""
    u = _clip(action, limit)
    delta_prev = ls[LS_DELTA]
    loop_advance(ls, work, pcache, a, u)
    extra[X_U_CMD] = u
    extra[X_ACTION] = u
    _observe(ls, obs, 0.0)
    return _cost(ls, w, delta_prev, u, a.period)


@njit
def _control(ls, a, cp, cwork, n_state, extra):
    """The law's command for the loop's current sample into ``extra[X_U_CTRL]``, exactly as
    the batch kernel calls it (same inputs and workspace vectors, the controller's period); a
    non-finite command ends the loop as the kernel does (non-finite, at this sample)."""
    u = law_step(cp, ls[LS_MEAS:LS_MEAS + N_MEAS], ls[LS_Z_REF], ls[LS_THETA_REF],
                 a.period, cwork[O_STATE:O_STATE + n_state], cwork[O_INFO:O_INFO + INFO_SIZE],
                 cwork[O_STATE + n_state:])
    extra[X_U_CTRL] = u
    if not math.isfinite(u):
        ls[LS_STATUS] = STATUS_NONFINITE
        ls[LS_T_END] = ls[LS_K] * a.dt


@njit
def residual_reset(ls, work, pcache, a, cp, cwork, state0, x0, obs, extra):
    """Start the loop at ``x0`` and the controller at ``state0`` (its workspace ``cwork`` of
    :func:`afsmc.sim.closed_loop.workspace` zeroed, as the kernel's), take the law's first
    command and observe."""
    loop_reset(ls, work, pcache, a, x0)
    cwork[:] = 0.0
    for r in range(state0.shape[0]):
        cwork[O_STATE + r] = state0[r]
    extra[:] = 0.0
    _control(ls, a, cp, cwork, state0.shape[0], extra)
    _observe(ls, obs, extra[X_U_CTRL])


@njit
def residual_step(ls, work, pcache, a, cp, cwork, n_state, w, obs, extra, limit, action):
    """Fly one period with the controller's command plus the residual ``action`` (rad,
    clipped to +-``limit``), then take the law's command for the new sample; observe;
    return the step cost."""
    r = _clip(action, limit)
    u = extra[X_U_CTRL] + r
    delta_prev = ls[LS_DELTA]
    status = loop_advance(ls, work, pcache, a, u)
    extra[X_U_CMD] = u
    extra[X_ACTION] = r
    if status == STATUS_OK:
        _control(ls, a, cp, cwork, n_state, extra)
    _observe(ls, obs, extra[X_U_CTRL])
    return _cost(ls, w, delta_prev, r, a.period)


def entry_point(fn, args: tuple):
    """The compiled overload of ``fn`` for the arguments ``args`` (compiled, or loaded from
    the disk cache, if needed), to be called with arguments of exactly these types: it skips
    the dispatcher's typing of every argument on every call. Under ``NUMBA_DISABLE_JIT``
    (``fn`` is a Python function) ``fn`` itself."""
    typeof = getattr(fn, "typeof_pyval", None)
    if typeof is None:
        return fn
    return fn.compile(tuple(typeof(arg) for arg in args))
