"""Tracking metrics computed online, sample by sample (the only implementation of them).

E_z, E_u, E_s follow eq. (32) over a window [t0, t1] (docs/paper-reading.md, R13):
E_z = mean (z_ref - z)^2, E_s = mean s^2 (s_d = 0), E_u = mean (u - mean u)^2 (u_d is the
window mean of u, reading R13). Over the whole run: IAE = int |e| dt, ISE = int e^2 dt,
max |u|, total variation sum |u_k - u_k-1| (chattering), the peak depth error max |e|, 2 % settling time (last time |e|
exceeds 2 % of the step), overshoot in % of the step, steady-state error (window mean of e).
Fin use over the whole run, u the fin angle sampled every integration step: RMS of u, RMS of
its rate (u_k - u_k-1) / dt, the share of samples with |u| at the fin limit u_max (within
1e-9), and reversals per second (a reversal: the fin turns back by more than
``REVERSAL_BAND`` from its last extreme; smaller dither does not count). With the state:
ISE_w = int w^2 dt, ISE_q, ISE_theta likewise and ISU = int u^2 dt (the plant's state and
fin angle as they are, not relative to a trim), so that about the origin a weighted sum of
ISE_w, ISE_q, ISE_theta, ISE and ISU is the quadratic cost int x'Q x + R u^2 dt of a
diagonal Q (the cost of eq. LQ-1, afsmc.design.lqr). The sea surface and the seabed
(:func:`boundary_update`): min_depth and max_depth, the least and the greatest depth z of
the vehicle's centre (m);
surface_time, the time its hull was out of the water (z above the hull's radius, s); and
min_clearance, the least distance from the hull to the seabed (m; inf: no seabed).
The step is z_ref(end) - z(0) (for a raw step it equals e(0)); for a mission without a net
depth change (step 0) the band is 0.02 m and the overshoot is reported as 0.
"""
from __future__ import annotations

import math

import numpy as np
from ..jit import njit

(N_WIN, SUM_EZ2, SUM_S2, U_MEAN, U_M2, IAE, ISE, MAX_U, TV_U, U_PREV, LAST_OUT, OVERSHOOT,
 SUM_E, E0, COUNT, SUM_U2, SUM_DU2, N_LIMIT, REV_N, REV_DIR, REV_EXT, ISE_W, ISE_Q, ISE_TH, ISU,
 BAND, E0_SIGN, MIN_Z, MIN_CLEAR, N_ABOVE, T_SURFACE, T_SEABED, MAX_Z, PEAK_E,
 ACC_SIZE) = range(35)

METRIC_NAMES = ("E_z", "E_u", "E_s", "IAE", "ISE", "settling_time", "overshoot_pct",
                "steady_state_error", "max_abs_u", "total_variation_u", "window_samples",
                "rms_u", "rms_u_rate", "limit_pct", "reversals_per_s", "ISE_w", "ISE_q",
                "ISE_theta", "ISU", "min_depth", "surface_time", "min_clearance", "max_depth",
                "peak_depth_error")
(M_EZ, M_EU, M_ES, M_IAE, M_ISE, M_SETTLING, M_OVERSHOOT, M_SSE, M_MAX_U, M_TV_U, M_WINDOW,
 M_RMS_U, M_RMS_RATE, M_LIMIT, M_REVERSALS, M_ISE_W, M_ISE_Q, M_ISE_TH, M_ISU, M_MIN_DEPTH,
 M_SURFACE_TIME, M_MIN_CLEARANCE, M_MAX_DEPTH, M_PEAK_E) = range(24)
assert len(METRIC_NAMES) == M_PEAK_E + 1
#: The metrics where more is better (every other one: less is better): a summary's worst
#: value of these is the least, its tail the low one; an upper bound on them means nothing.
HIGHER_IS_BETTER = frozenset({"min_depth", "min_clearance", "surface_clearance"})
#: The settling band: a fraction of the step's size (2 %); the one declaration of it, read
#: online here and offline by :func:`afsmc.analysis.metrics.step_response`.
SETTLING_BAND = 0.02
#: The band of a run whose reference makes no net depth change (m).
ZERO_STEP_BAND = 0.02
#: A fin reversal counts once the fin has turned back by more than this from its last
#: extreme (rad; 0.1 deg): sensor-noise dither below it is not chattering.
REVERSAL_BAND = math.radians(0.1)


@njit
def settling_band(step):
    """The settling band (m) of a step of ``step`` metres: SETTLING_BAND of its size, or
    ZERO_STEP_BAND for a step of zero."""
    return SETTLING_BAND * abs(step) if step != 0.0 else ZERO_STEP_BAND


@njit
def metrics_init(acc, step):
    """Reset the accumulator for a run whose reference changes depth by ``step`` (m)."""
    acc[:] = 0.0
    acc[LAST_OUT] = -1.0
    acc[E0] = step
    acc[BAND] = settling_band(step)
    acc[E0_SIGN] = math.copysign(1.0, step)
    acc[MIN_Z] = math.inf
    acc[MIN_CLEAR] = math.inf
    acc[MAX_Z] = -math.inf
    acc[T_SURFACE] = -1.0
    acc[T_SEABED] = -1.0


@njit(forceinline=True)
def _reversal_update(acc, u):
    """Count a reversal when u turns back by more than REVERSAL_BAND from its last extreme."""
    d = acc[REV_DIR]
    if d == 0.0:
        if abs(u - acc[REV_EXT]) > REVERSAL_BAND:
            acc[REV_DIR] = 1.0 if u > acc[REV_EXT] else -1.0
            acc[REV_EXT] = u
    elif (u - acc[REV_EXT]) * d >= 0.0:
        acc[REV_EXT] = u                            # still moving the same way: new extreme
    elif abs(u - acc[REV_EXT]) > REVERSAL_BAND:
        acc[REV_N] += 1.0
        acc[REV_DIR] = -d
        acc[REV_EXT] = u


@njit(forceinline=True)
def metrics_update(acc, t, dt, e, s, u, w, q, theta, u_max, t0, t1):
    """Add the sample (t, e = z_ref - z, s, fin angle u, state w, q, theta); dt is the sample
    spacing (for the integrals), u_max the fin limit (inf: none)."""
    if acc[COUNT] > 0.0:
        du = u - acc[U_PREV]
        acc[TV_U] += abs(du)
        acc[SUM_DU2] += du * du
        acc[IAE] += abs(e) * dt
        acc[ISE] += e * e * dt
        acc[ISE_W] += w * w * dt
        acc[ISE_Q] += q * q * dt
        acc[ISE_TH] += theta * theta * dt
        acc[ISU] += u * u * dt
        _reversal_update(acc, u)
    else:
        acc[REV_EXT] = u
    acc[U_PREV] = u
    acc[COUNT] += 1.0
    acc[SUM_U2] += u * u
    if abs(u) >= u_max * (1.0 - 1e-9):
        acc[N_LIMIT] += 1.0
    if abs(u) > acc[MAX_U]:
        acc[MAX_U] = abs(u)
    peak = acc[PEAK_E]
    acc[PEAK_E] = abs(e) if abs(e) > peak else peak
    if abs(e) > acc[BAND]:                       # the band and the sign: metrics_init
        acc[LAST_OUT] = t
    if acc[E0] != 0.0:
        over = -e * acc[E0_SIGN]                     # beyond the target, in m (see below)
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


#: What :func:`boundary_update` finds at a sample: nothing, the hull out of the water, the
#: hull in the seabed.
NO_CONTACT, CONTACT_SURFACE, CONTACT_SEABED = 0, 1, 2


@njit(forceinline=True)
def boundary_update(acc, t, z, surface_z, bed_z):
    """Add the sample (t, depth z of the vehicle's centre) to the sea-surface and seabed
    metrics: the least depth, the least clearance ``bed_z - z`` (``bed_z``: the seabed's
    depth under the vehicle less the hull's radius; inf: no seabed), and, when the hull is
    out of the water (z < ``surface_z``, the hull's radius; -inf: no surface) or in the
    seabed, the sample's count and the first time of each (:func:`_contact`). Returns
    NO_CONTACT, CONTACT_SURFACE or CONTACT_SEABED. Per sample two minima and two comparisons:
    the counting is off the common path (BENCHMARKS.md, "Eleventh pass")."""
    least, most = acc[MIN_Z], acc[MAX_Z]
    acc[MIN_Z] = z if z < least else least
    acc[MAX_Z] = z if z > most else most
    clear = bed_z - z
    closest = acc[MIN_CLEAR]
    acc[MIN_CLEAR] = clear if clear < closest else closest
    if z < surface_z or clear < 0.0:
        return _contact(acc, t, z < surface_z, clear < 0.0)
    return NO_CONTACT


@njit(forceinline=True)
def _contact(acc, t, above, below):
    """A sample with the hull out of the water (``above``) or in the seabed (``below``; both
    where a seabed lies within a hull's diameter of the surface): counted, and each one's
    time kept when it is the first; returns CONTACT_SURFACE when above, else
    CONTACT_SEABED."""
    if below and acc[T_SEABED] < 0.0:
        acc[T_SEABED] = t
    if above:
        acc[N_ABOVE] += 1.0
        if acc[T_SURFACE] < 0.0:
            acc[T_SURFACE] = t
        return CONTACT_SURFACE
    return CONTACT_SEABED


@njit
def metrics_finalize(acc, dt, t_last, out):
    """Write the metrics (order of METRIC_NAMES) into out. Empty window: E_* are inf; still
    outside the 2 % band at the last sample t_last: settling time inf."""
    n = acc[N_WIN]
    inf = math.inf
    out[M_EZ] = acc[SUM_EZ2] / n if n > 0 else inf
    out[M_EU] = acc[U_M2] / n if n > 0 else inf
    out[M_ES] = acc[SUM_S2] / n if n > 0 else inf
    out[M_IAE] = acc[IAE]
    out[M_ISE] = acc[ISE]
    if acc[LAST_OUT] >= t_last:
        out[M_SETTLING] = inf
    else:
        out[M_SETTLING] = acc[LAST_OUT] + dt if acc[LAST_OUT] >= 0.0 else 0.0
    # the largest excursion beyond the target over the step's size: divided once here, not
    # per sample; the same bits, as rounding is monotone (a <= b: a / c <= b / c for c > 0).
    # A step that is not finite gave 0 per sample (or nan, never larger), so 0 here too.
    step = acc[E0]
    out[M_OVERSHOOT] = 100.0 * (acc[OVERSHOOT] / abs(step) if step != 0.0 and
                                math.isfinite(step) else 0.0)
    out[M_SSE] = acc[SUM_E] / n if n > 0 else inf
    out[M_MAX_U] = acc[MAX_U]
    out[M_TV_U] = acc[TV_U]
    out[M_WINDOW] = n
    count = acc[COUNT]
    out[M_RMS_U] = math.sqrt(acc[SUM_U2] / count) if count > 0 else inf
    out[M_RMS_RATE] = math.sqrt(acc[SUM_DU2] / (count - 1)) / dt if count > 1 and dt > 0 \
        else inf
    out[M_LIMIT] = 100.0 * acc[N_LIMIT] / count if count > 0 else inf
    out[M_REVERSALS] = acc[REV_N] / t_last if t_last > 0 else 0.0
    out[M_ISE_W] = acc[ISE_W]
    out[M_ISE_Q] = acc[ISE_Q]
    out[M_ISE_TH] = acc[ISE_TH]
    out[M_ISU] = acc[ISU]
    out[M_MIN_DEPTH] = acc[MIN_Z]
    out[M_SURFACE_TIME] = acc[N_ABOVE] * dt                 # samples above, each dt long
    out[M_MIN_CLEARANCE] = acc[MIN_CLEAR]
    out[M_MAX_DEPTH] = acc[MAX_Z]
    out[M_PEAK_E] = acc[PEAK_E]


def metrics_of_series(t, e, s, u, t0, t1, step=None, *, w=None, q=None, theta=None,
                      u_max=math.inf, z=None, surface_z=-math.inf,
                      bed_z=math.inf) -> dict[str, float]:
    """The same metrics over logged arrays (uniform spacing), for data from anywhere.
    ``step`` defaults to e[0] (a raw step reference); the states w, q, theta (for ISE_w,
    ISE_q, ISE_theta) default to zeros, the fin limit ``u_max`` to none. The depth ``z`` (for
    min_depth, surface_time, min_clearance; with ``surface_z`` and ``bed_z`` as in
    :func:`boundary_update`): when it is not given those three metrics are nan (not
    measured), never a made-up depth."""
    t, e, s, u = (np.asarray(a, dtype=float) for a in (t, e, s, u))
    w, q, theta = (np.zeros_like(t) if a is None else np.asarray(a, dtype=float)
                   for a in (w, q, theta))
    depth = None if z is None else np.asarray(z, dtype=float)
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    acc = np.empty(ACC_SIZE)
    metrics_init(acc, float(e[0]) if step is None else float(step))
    for k in range(len(t)):
        metrics_update(acc, t[k], dt, e[k], s[k], u[k], w[k], q[k], theta[k], float(u_max),
                       t0, t1)
        if depth is not None:
            boundary_update(acc, t[k], depth[k], float(surface_z), float(bed_z))
    out = np.empty(len(METRIC_NAMES))
    metrics_finalize(acc, dt, t[-1] if len(t) else 0.0, out)
    if depth is None:
        out[[M_MIN_DEPTH, M_SURFACE_TIME, M_MIN_CLEARANCE, M_MAX_DEPTH]] = math.nan
    return dict(zip(METRIC_NAMES, out.tolist()))


def boundary_metrics(online: dict, notes: dict | None = None,
                     surface_z: float = -math.inf) -> dict:
    """The sea-surface and seabed metrics of a run from its online metrics
    (:mod:`afsmc.sim.online_metrics`): ``min_depth``, ``max_depth`` (m), ``surface_time`` (s),
    ``surface_clearance`` (m: the least distance from the hull's top to the surface,
    min_depth - ``surface_z``; None without a surface) and ``min_clearance`` (m: to the
    seabed; None without one), the reasons of a None in ``notes``.

    Parameters
    ----------
    online : dict
        The run's online metrics (:meth:`afsmc.sim.SimResult.scenario_metrics`).
    notes : dict, optional
        Filled with the reason of a None.
    surface_z : float
        The depth above which the hull is out of the water (:attr:`afsmc.sim.SimResult.
        surface_z`); -inf: no surface.

    Returns
    -------
    dict
        The five metrics.
    """
    clear = online["min_clearance"]
    if notes is not None:
        if math.isinf(clear):
            notes["min_clearance"] = "not applicable: no seabed (seabed_depth inf, not a " \
                "seabed mission)"
        if math.isinf(surface_z):
            notes["surface_clearance"] = "not applicable: no surface (surface = false: " \
                "depths relative to an operating depth)"
    return {"min_depth": online["min_depth"], "max_depth": online["max_depth"],
            "surface_time": online["surface_time"],
            "surface_clearance": None if math.isinf(surface_z) else
            online["min_depth"] - surface_z,
            "min_clearance": None if math.isinf(clear) else clear}


def pitch_rms(online: dict, duration: float) -> float:
    """The RMS pitch angle of a run over its duration: sqrt(ISE_theta / duration) (rad), from
    the online ISE_theta = sum theta_k^2 dt (one definition for ``compare`` and campaigns).

    Parameters
    ----------
    online : dict
        The run's online metrics (:meth:`afsmc.sim.SimResult.scenario_metrics`).
    duration : float
        The run's duration (s), > 0.

    Returns
    -------
    float
    """
    return math.sqrt(online["ISE_theta"] / duration)
