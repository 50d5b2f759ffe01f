"""Tracking metrics computed online, sample by sample (the only implementation of them).

E_z, E_u, E_s follow eq. (32) over a window [t0, t1] (docs/paper-reading.md, R13):
E_z = mean (z_ref - z)^2, E_s = mean s^2 (s_d = 0), E_u = mean (u - mean u)^2 (u_d is the
window mean of u, reading R13). Over the whole run: IAE = int |e| dt, ISE = int e^2 dt,
max |u|, total variation sum |u_k - u_k-1| (chattering), 2 % settling time (last time |e|
exceeds 2 % of the step), overshoot in % of the step, steady-state error (window mean of e).
The step is z_ref(end) - z(0) (for a raw step it equals e(0)); for a mission without a net
depth change (step 0) the band is 0.02 m and the overshoot is reported as 0.
"""
from __future__ import annotations

import math

import numpy as np
from ..jit import njit

(N_WIN, SUM_EZ2, SUM_S2, U_MEAN, U_M2, IAE, ISE, MAX_U, TV_U, U_PREV, LAST_OUT, OVERSHOOT,
 SUM_E, E0, COUNT, ACC_SIZE) = range(16)

METRIC_NAMES = ("E_z", "E_u", "E_s", "IAE", "ISE", "settling_time", "overshoot_pct",
                "steady_state_error", "max_abs_u", "total_variation_u", "window_samples")


@njit
def metrics_init(acc, step):
    """Reset the accumulator for a run whose reference changes depth by ``step`` (m)."""
    acc[:] = 0.0
    acc[LAST_OUT] = -1.0
    acc[E0] = step


@njit(inline="always")
def metrics_update(acc, t, dt, e, s, u, t0, t1):
    """Add the sample (t, e = z_ref - z, s, u); dt is the sample spacing (for the integrals)."""
    if acc[COUNT] > 0.0:
        acc[TV_U] += abs(u - acc[U_PREV])
        acc[IAE] += abs(e) * dt
        acc[ISE] += e * e * dt
    acc[U_PREV] = u
    acc[COUNT] += 1.0
    if abs(u) > acc[MAX_U]:
        acc[MAX_U] = abs(u)
    band = 0.02 * abs(acc[E0]) if acc[E0] != 0.0 else 0.02
    if abs(e) > band:
        acc[LAST_OUT] = t
    if acc[E0] != 0.0:
        over = -e * math.copysign(1.0, acc[E0]) / abs(acc[E0])
        if over > acc[OVERSHOOT]:
            acc[OVERSHOOT] = over
    if t >= t0 and t <= t1:
        acc[N_WIN] += 1.0
        acc[SUM_EZ2] += e * e
        acc[SUM_S2] += s * s
        acc[SUM_E] += e
        delta = u - acc[U_MEAN]                      # Welford
        acc[U_MEAN] += delta / acc[N_WIN]
        acc[U_M2] += delta * (u - acc[U_MEAN])


@njit
def metrics_finalize(acc, dt, t_last, out):
    """Write the metrics (order of METRIC_NAMES) into out. Empty window: E_* are inf; still
    outside the 2 % band at the last sample t_last: settling time inf."""
    n = acc[N_WIN]
    inf = math.inf
    out[0] = acc[SUM_EZ2] / n if n > 0 else inf
    out[1] = acc[U_M2] / n if n > 0 else inf
    out[2] = acc[SUM_S2] / n if n > 0 else inf
    out[3] = acc[IAE]
    out[4] = acc[ISE]
    if acc[LAST_OUT] >= t_last:
        out[5] = inf
    else:
        out[5] = acc[LAST_OUT] + dt if acc[LAST_OUT] >= 0.0 else 0.0
    out[6] = 100.0 * acc[OVERSHOOT]
    out[7] = acc[SUM_E] / n if n > 0 else inf
    out[8] = acc[MAX_U]
    out[9] = acc[TV_U]
    out[10] = n


def metrics_of_series(t, e, s, u, t0, t1, step=None) -> dict[str, float]:
    """The same metrics over logged arrays (uniform spacing), for data from anywhere.
    ``step`` defaults to e[0] (a raw step reference)."""
    t, e, s, u = (np.asarray(a, dtype=float) for a in (t, e, s, u))
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    acc = np.empty(ACC_SIZE)
    metrics_init(acc, float(e[0]) if step is None else float(step))
    for k in range(len(t)):
        metrics_update(acc, t[k], dt, e[k], s[k], u[k], t0, t1)
    out = np.empty(len(METRIC_NAMES))
    metrics_finalize(acc, dt, t[-1] if len(t) else 0.0, out)
    return dict(zip(METRIC_NAMES, out.tolist()))
