"""The compiled closed-loop kernel: many scenarios, fixed-step RK4, ZOH controller.

This is the hot loop. It calls the same compiled plant, law and metric functions that the
rest of the package uses; there is no second copy of any equation.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..control import laws
from .online_metrics import ACC_SIZE, metrics_finalize, metrics_init, metrics_update
from .plant import rk4_step

STATUS_OK, STATUS_NONFINITE, STATUS_BOUND = 0, 1, 2
LOG_T, LOG_W, LOG_Q, LOG_THETA, LOG_Z, LOG_ZREF, LOG_S, LOG_U, LOG_UEQ, LOG_UCR, LOG_SDOT = range(11)
LOG_COLUMNS = ("t", "w", "q", "theta", "z", "z_ref", "s", "u", "u_eq", "u_cr", "s_dot")


@njit(cache=True)
def run_one(i, plant, kind, sa, ap, x0, z_ref, n_steps, dt, ratio, log_every, t0, t1, bound,
            log, metrics):
    """Simulate scenario i; returns (status, time of divergence or -1, samples logged)."""
    x = x0.copy()
    e = np.empty(4)
    state = np.zeros(laws.STATE_SIZE)
    info = np.zeros(laws.INFO_SIZE)
    work = np.empty((5, 4))
    acc = np.empty(ACC_SIZE)
    metrics_init(acc)
    u = 0.0
    n_logged = 0
    status = STATUS_OK
    t_div = -1.0
    dt_c = dt * ratio
    for k in range(n_steps + 1):
        t = k * dt
        if k % ratio == 0:
            for r in range(4):
                e[r] = x[r]
            e[3] -= z_ref
            u = laws.control_step(kind, sa, ap, e, dt_c, state, info)
            if not math.isfinite(u):
                status, t_div = STATUS_NONFINITE, t
                break
        metrics_update(acc, t, dt, z_ref - x[3], info[laws.INFO_S], u, t0, t1)
        if log.shape[0] > 0 and k % log_every == 0 and n_logged < log.shape[0]:
            row = log[n_logged]
            row[LOG_T] = t
            for r in range(4):
                row[LOG_W + r] = x[r]
            row[LOG_ZREF] = z_ref
            row[LOG_S] = info[laws.INFO_S]
            row[LOG_U] = u
            row[LOG_UEQ] = info[laws.INFO_U_EQ]
            row[LOG_UCR] = info[laws.INFO_U_CR]
            row[LOG_SDOT] = info[laws.INFO_S_DOT]
            n_logged += 1
        if k == n_steps:
            break
        rk4_step(t, x, u, dt, plant, i, work)
        for r in range(4):
            if not math.isfinite(x[r]):
                status = STATUS_NONFINITE
            elif abs(x[r]) > bound:
                status = STATUS_BOUND
        if status != STATUS_OK:
            t_div = t + dt
            break
    t_last = (n_steps if status == STATUS_OK else k) * dt
    metrics_finalize(acc, dt, t_last, metrics)
    return status, t_div, n_logged


@njit(cache=True, nogil=True)
def run_batch(lo, hi, plant, kind, sa, ap, x0, z_ref, n_steps, dt, ratio, log_every, t0, t1,
              bound, logs, metrics, status, t_div, n_logged):
    """Scenarios lo..hi-1; outputs are written into the arrays given. Releases the GIL, so
    that threads can run disjoint slices of one batch on several cores."""
    for i in range(lo, hi):
        st, td, nl = run_one(i, plant, kind, sa, ap, x0[i], z_ref[i], n_steps, dt, ratio,
                             log_every, t0, t1, bound, logs[i], metrics[i])
        status[i] = st
        t_div[i] = td
        n_logged[i] = nl
