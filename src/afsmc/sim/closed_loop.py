"""The compiled closed-loop kernel: many scenarios, fixed-step RK4, sampled controller.

Per integration step k (t = k dt): sensors sample and hold; the reference generator advances;
every ``ratio`` steps the controller computes u_cmd from the measured error; the fin follows
u_cmd (saturation, rate, lag); metrics and log take the sample; RK4 advances the plant with the
fin angle held. This is the hot loop; it calls the same compiled plant, sensor, actuator, law and
metric functions as the rest of the package; there is no second copy of any equation.

The kernel allocates nothing: its vectors live in a workspace the caller passes (rows ``W_*``),
and it is compiled without numba's reference counting (``_nrt=False``). Reference counting of
the array arguments of every inlined call cost about 80 ns per call, more than the arithmetic
(BENCHMARKS.md).
"""
from __future__ import annotations

import math

import numpy as np
from ..jit import njit

from ..control import laws
from .actuator import fin_update
from .missions import MISSION_TIME, reference_update
from .online_metrics import ACC_SIZE, metrics_finalize, metrics_init, metrics_update
from ..models.nonlinear import C_U
from .plant import N_STATE, R_COEF, rk4_step
from .sensors import measure

STATUS_OK, STATUS_NONFINITE, STATUS_BOUND, STATUS_PITCH, STATUS_INTERRUPTED = 0, 1, 2, 3, 4
#: The kernel looks at the stop flag every this many steps (about 0.1-1 ms of work).
STOP_CHECK_EVERY = 1024
LOG_COLUMNS = ("t", "w", "q", "theta", "z", "x", "z_ref", "theta_ref", "s", "u_cmd", "u_fin",
               "u_eq", "u_cr", "s_dot", "z_meas")
(L_T, L_W, L_Q, L_TH, L_Z, L_X, L_ZREF, L_THREF, L_S, L_UCMD, L_UFIN, L_UEQ, L_UCR, L_SDOT,
 L_ZMEAS) = range(len(LOG_COLUMNS))
# workspace rows (one vector each)
W_X, W_MEAS, W_E, W_CTRL, W_STATE, W_INFO, W_K1, W_K2, W_K3, W_K4, W_XS, W_ACC, W_REF = range(13)


def workspace(ap) -> np.ndarray:
    """A workspace for :func:`run_one` (one per thread) for the controller arrays ``ap``."""
    return np.zeros((13, max(ACC_SIZE, N_STATE, laws.STATE_SIZE, laws.control_scratch_size(ap))))


@njit(_nrt=False)
def run_one(i, plant, kind, sa, ap, fin, sensors, seed, mission, z_offset, x0, n_steps, dt,
            ratio, log_every, t0, t1, bound, max_pitch, log, metrics, stop, work):
    """Simulate scenario i; returns (status, time of divergence or -1, samples logged).
    ``stop[0] != 0`` (set by another thread, e.g. on Ctrl-C) ends the run within
    ``STOP_CHECK_EVERY`` steps with STATUS_INTERRUPTED."""
    work[:, :] = 0.0
    x, meas, e, scratch = work[W_X, :N_STATE], work[W_MEAS, :4], work[W_E, :4], work[W_CTRL]
    state, info = work[W_STATE, :laws.STATE_SIZE], work[W_INFO, :laws.INFO_SIZE]
    k1, k2, k3, k4 = work[W_K1, :N_STATE], work[W_K2, :N_STATE], work[W_K3, :N_STATE], \
        work[W_K4, :N_STATE]
    xs, acc, rstate = work[W_XS, :N_STATE], work[W_ACC, :ACC_SIZE], work[W_REF, :2]
    for r in range(N_STATE):
        x[r] = x0[r]
    U = plant.rows[i, R_COEF + C_U]
    rstate[0] = x0[3]
    step = 0.0
    if mission.kind == MISSION_TIME:
        step = mission.zs[-1] + z_offset - x0[3]
    metrics_init(acc, step)
    u_cmd = 0.0
    delta = 0.0
    n_logged = 0
    status = STATUS_OK
    t_div = -1.0
    dt_c = dt * ratio
    k = 0
    for k in range(n_steps + 1):
        t = k * dt
        if k % STOP_CHECK_EVERY == 0 and stop[0] != 0:
            status, t_div = STATUS_INTERRUPTED, t
            break
        measure(x, k, seed, sensors, meas)
        z_ref, v_ref = reference_update(t, x[4], U, mission, z_offset, dt, rstate)
        th_ref = -math.asin(min(max(v_ref / U, -0.9), 0.9))
        if k % ratio == 0:
            e[0], e[1], e[2], e[3] = meas[0], meas[1], meas[2] - th_ref, meas[3] - z_ref
            u_cmd = laws.control_step(kind, sa, ap, e, dt_c, state, info, scratch)
            if not math.isfinite(u_cmd):
                status, t_div = STATUS_NONFINITE, t
                break
        delta = fin_update(delta, u_cmd, dt, fin)
        metrics_update(acc, t, dt, z_ref - x[3], info[laws.INFO_S], delta, t0, t1)
        if log.shape[0] > 0 and k % log_every == 0 and n_logged < log.shape[0]:
            j = n_logged
            log[j, L_T] = t
            for r in range(N_STATE):
                log[j, L_W + r] = x[r]
            log[j, L_ZREF] = z_ref
            log[j, L_THREF] = th_ref
            log[j, L_S] = info[laws.INFO_S]
            log[j, L_UCMD] = u_cmd
            log[j, L_UFIN] = delta
            log[j, L_UEQ] = info[laws.INFO_U_EQ]
            log[j, L_UCR] = info[laws.INFO_U_CR]
            log[j, L_SDOT] = info[laws.INFO_S_DOT]
            log[j, L_ZMEAS] = meas[3]
            n_logged += 1
        if k == n_steps:
            break
        rk4_step(t, x, delta, dt, plant, i, k1, k2, k3, k4, xs)
        for r in range(N_STATE):
            if not math.isfinite(x[r]):
                status = STATUS_NONFINITE
            elif r < 4 and abs(x[r]) > bound:
                status = STATUS_BOUND
        if status == STATUS_OK and abs(x[2]) > max_pitch:
            status = STATUS_PITCH
        if status != STATUS_OK:
            t_div = t + dt
            break
    metrics_finalize(acc, dt, k * dt, metrics)
    return status, t_div, n_logged


@njit(nogil=True, _nrt=False)
def run_batch(lo, hi, plant, kind, sa, ap, fin, sensors, seeds, mission, z_offset, x0, n_steps,
              dt, ratio, log_every, t0, t1, bound, max_pitch, logs, metrics, status, t_div,
              n_logged, stop, work):
    """Scenarios lo..hi-1; outputs are written into the arrays given; ``work`` is this call's
    workspace. Releases the GIL, so that threads can run disjoint slices of one batch on
    several cores."""
    for i in range(lo, hi):
        st, td, nl = run_one(i, plant, kind, sa, ap, fin, sensors, seeds[i], mission,
                             z_offset[i], x0[i], n_steps, dt, ratio, log_every, t0, t1, bound,
                             max_pitch, logs[i], metrics[i], stop, work)
        status[i] = st
        t_div[i] = td
        n_logged[i] = nl
