"""Navigation in the loop: what a vehicle measures, the faults of its sensors and fin, and the
estimator the law flies on.

Today's kernel gives a law the held samples of :mod:`afsmc.sim.sensors`: noisy, biased,
sampled, but always there. A REMUS-class vehicle has a pressure sensor (depth: noise, a
quantum, spikes, the waves' pressure), an attitude reference (pitch, pitch rate: noise, a
bias that walks) and a DVL whose bottom lock is lost above its range. This module is the
kernel's *navigation layer*: when a run has any of these (:attr:`Sensors.navigation`), an
estimator (:mod:`afsmc.estimators`) or faults (:class:`Fault`), the kernel's sensors
argument is a :class:`NavArrays` instead of a :class:`~afsmc.sim.sensors.SensorArrays`, and
numba compiles the kernel's four navigation calls from its type:

=========================  ====================================================================
``nav_measure``            the sensors sample (channel by channel, at their rates), with the
                           faults of the moment; a sample that is not finite is refused
``nav_estimate``           once per controller period, before the law: the estimator's step
                           (when there is one) and its metrics; STATUS_ESTIMATOR when its
                           estimate or covariance is no longer finite
``nav_law_input``          the vector the law reads: the held samples, the estimate, or (with
                           ``offset_free``) the estimate less the estimated trim
``nav_command``            the law's command, plus the estimated trim's fin with
                           ``offset_free``
``nav_fin``, ``plant_fin`` a jammed fin (the servo stuck) and a fin offset (the plant's fin
                           is the servo's plus the offset)
=========================  ====================================================================

For a SensorArrays every one of them is the identity (or today's :func:`measure`), resolved
at compile time: a run without navigation compiles to today's kernel, bit for bit.

Sampling of channel c at step k (every ``period_steps[c]`` steps; t = k dt):

    y_c = x_c(t - delay_c) + b_c + b_step_c(t) + beta_c(t) + sigma_c n + spike
          (+ the waves' pressure head on z), rounded to the quantum, unless a fault of the
          moment drops it (no sample), makes it NaN (refused, counted) or holds it (stuck:
          the value before the fault, reported as new)

beta_c is the bias's random walk, a spike a draw of ``spike_std`` with probability
``spike_prob``. The DVL (c = w) is not sampled without bottom lock (altitude above the seabed
beyond ``dvl_max_altitude``) or when a sample drops out (``dvl_dropout``). Every draw comes
from the counter-based streams of :mod:`afsmc.sim.sensors`, keyed by (scenario seed, stream,
sample index): the noise is the same draw as without the navigation layer.

Faults (:class:`Fault`) act in a window [start, end) of time: ``dropout``, ``nan``, ``stuck``,
``bias_step`` (``value`` added to the bias), ``delay`` (``value`` seconds, at most
:data:`MAX_DELAY_STEPS` integration steps) on a channel; ``fin_jam`` (the fin stuck at
``value`` rad) and ``fin_offset`` (``value`` rad added to the plant's fin). A fault never
puts a NaN into a command: refused samples leave the last valid one held.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba.extending import overload

from ..errors import InputError
from ..estimators.contract import (EST_INFO_SIZE, EST_OUT, OUT_P, Estimator,
                                   estimator_step)
from ..jit import njit
from .sensors import (CHANNELS, SensorArrays, Sensors, measure, sensor_batch,
                      standard_normal, uniform)
from .missions import MISSION_SEABED, profile
from .status import STATUS_ESTIMATOR, STATUS_OK
from .views import view

#: The longest measurement delay, in integration steps (the delay ring's length - 1).
MAX_DELAY_STEPS = 255
#: The most faults of one scenario.
MAX_FAULTS = 16
#: The longest estimator state the workspace holds.
MAX_EST_STATE = 96
FAULT_KINDS = ("dropout", "nan", "stuck", "bias_step", "delay", "fin_jam", "fin_offset")
(FK_DROPOUT, FK_NAN, FK_STUCK, FK_BIAS, FK_DELAY, FK_FIN_JAM, FK_FIN_OFFSET) = range(7)
_SENSOR_FAULTS = FAULT_KINDS[:5]
#: Streams of the navigation draws (the noise of channel c is stream c, as in sensors.py).
_WALK, _SPIKE, _SPIKE_SIZE, _DROPOUT = 16, 20, 24, 28

#: The navigation block of a run's workspace: (name, length), in order.
NAV_VECTORS = (("fresh", 4), ("out", EST_OUT), ("info", EST_INFO_SIZE), ("law_y", 4),
               ("cmd", 2), ("walk", 4), ("stuck", 4), ("stuck_on", 4), ("seen", 4), ("acc", 16),
               ("est", MAX_EST_STATE), ("ring", 4 * (MAX_DELAY_STEPS + 1)))


def _offsets(vectors):
    out, at = {}, 0
    for name, length in vectors:
        out[name] = at
        at += length
    out["end"] = at
    return out


NAV_OFFSETS = _offsets(NAV_VECTORS)
NAV_SIZE = NAV_OFFSETS["end"]
(N_FRESH, N_OUT, N_INFO, N_LAWY, N_CMD, N_WALK, N_STUCK, N_STUCK_ON, N_SEEN, N_ACC, N_EST,
 N_RING) = (NAV_OFFSETS[k] for k in ("fresh", "out", "info", "law_y", "cmd", "walk", "stuck",
                                     "stuck_on", "seen", "acc", "est", "ring"))
#: The accumulators of the estimation metrics (the ``acc`` vector).
(A_E2_W, A_E2_Q, A_E2_TH, A_E2_Z, A_N, A_NEES, A_N_NEES, A_NIS, A_DOF, A_REJECTED,
 A_SETTLE, A_NONFINITE, A_N_NIS, A_OUT_NOW) = range(14)
#: The navigation metrics, after the kernel's METRIC_NAMES: estimation error RMS per state,
#: the mean NEES (4 degrees of freedom) and NIS (per step; with its mean degrees of freedom),
#: the time the heave-offset estimate settles within 10 % of the true offset for good
#: (SETTLE_SHARE, SETTLE_FLOOR; inf: still outside at the last step; NaN for an estimator
#: without load offsets), the samples refused (non-finite, or beyond the estimator's gate),
#: the estimator's steps, and the steps the mean NIS and NEES are over.
NAV_METRIC_NAMES = ("est_rms_w", "est_rms_q", "est_rms_theta", "est_rms_z", "nees_mean",
                    "nis_mean", "nis_dof_mean", "trim_settle_time", "rejected_samples",
                    "est_steps", "nis_steps", "nees_steps")
#: The navigation columns of the log (after the controller's internals).
NAV_LOG_COLUMNS = ("w_meas", "q_meas", "theta_meas", "w_hat", "q_hat", "theta_hat", "z_hat",
                   "dZ_hat", "dM_hat", "nis", "trace_P")
#: How close the heave-offset estimate must stay to the truth for ``trim_settle_time``: within
#: SETTLE_SHARE of the true offset, or SETTLE_FLOOR newtons if that is more (a true offset
#: of 0 has a band too).
SETTLE_SHARE = 0.1
SETTLE_FLOOR = 0.5


@dataclass(frozen=True)
class Fault:
    """One fault of a run, in the window [start, end) of time (module docstring).

    Parameters
    ----------
    kind : str
        One of :data:`FAULT_KINDS`.
    channel : str
        The sensor: "w" (DVL), "q", "theta" (attitude reference), "z" (pressure); "fin" for
        ``fin_jam`` and ``fin_offset``.
    start : float
        When the fault starts (s), >= 0.
    end : float
        When it ends (s), > start; inf: to the end of the run.
    value : float
        ``bias_step``: the bias added (channel unit); ``delay``: the delay (s);
        ``fin_jam``: the angle the fin is stuck at (rad); ``fin_offset``: the offset (rad);
        unused for the others.

    Raises
    ------
    InputError
        On creation, naming the key.
    """

    kind: str
    channel: str
    start: float = 0.0
    end: float = math.inf
    value: float = 0.0

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise InputError("<argument>", "fault.kind", f"one of {', '.join(FAULT_KINDS)}",
                             repr(self.kind))
        channels = ("fin",) if self.kind in ("fin_jam", "fin_offset") else CHANNELS
        if self.channel not in channels:
            raise InputError("<argument>", "fault.channel", f"one of {', '.join(channels)} "
                             f"for a {self.kind} fault", repr(self.channel))
        for key in ("start", "end", "value"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or math.isnan(v) or \
                    (key != "end" and not math.isfinite(v)):
                raise InputError("<argument>", f"fault.{key}", "a finite number" +
                                 (" (inf: to the end)" if key == "end" else ""), repr(v))
        if not 0 <= self.start < self.end:
            raise InputError("<argument>", "fault.start, fault.end", "0 <= start < end",
                             f"{self.start!r}, {self.end!r}")
        if self.kind == "delay" and not self.value >= 0:
            raise InputError("<argument>", "fault.value", "a delay >= 0 s", repr(self.value))
        if self.kind == "fin_jam" and not abs(self.value) <= math.pi / 2:
            raise InputError("<argument>", "fault.value", "a fin angle within +-pi/2 rad",
                             repr(self.value))


class NavArrays(NamedTuple):
    """The navigation layer's inputs of n scenarios (:func:`nav_batch`): the kernel's sensors
    argument when a run has navigation."""

    sensors: SensorArrays     # noise, bias, periods (as without navigation)
    features: np.ndarray      # (n, 4, 4): resolution, bias_walk, spike_prob, spike_std
    dvl: np.ndarray           # (n, 4): has a DVL, bottom-lock range, dropout, wave pressure
    faults: np.ndarray        # (n, MAX_FAULTS, 5): kind (-1: none), channel, start, end, value
    delayed: np.ndarray       # (n,) int64: 1 when a scenario has a delay fault
    waves: np.ndarray         # (4, n, K): the plant's waves (K = 0: none)
    estimator: tuple          # the estimator's parameters (NoEstimator: none)
    est0: np.ndarray          # (est_state,) the estimator's initial state
    offset_free: bool         # the law flies the estimate less the estimated trim
    offsets: bool             # the estimator estimates load offsets (trim_settle_time)
    trim: np.ndarray          # (3, 2): [w_ss, theta_ss, u_ss] = trim [dZ, dM]
    truth: np.ndarray         # (n, 2): the true constant heave-force and moment offsets


class NoEstimator(NamedTuple):
    """No estimator: the law reads the held samples."""

    none: float = 0.0


@njit(forceinline=True)
def _no_estimate(ep, y, fresh, u, dt, state, out, info):
    return None


def nav_batch(sensors: list[Sensors], faults: list[tuple[Fault, ...]], dt: float,
              estimator: Estimator | None, offset_free: bool, waves, truth) -> NavArrays:
    """The :class:`NavArrays` of n scenarios: their sensors, faults (one tuple each), the
    batch's estimator (None: none) and the plant's waves ((4, n, K) or None).

    Parameters
    ----------
    sensors : list of Sensors
    faults : list of tuple of Fault
    dt : float
        The integration step (s).
    estimator : Estimator or None
    offset_free : bool
        The law flies the estimate less the estimated trim (an estimator with load offsets,
        ``trim_target``, needed).
    waves : ndarray (4, n, K) or None
    truth : ndarray (n, 2)
        The true constant heave-force and pitch-moment offsets (for the metrics).

    Returns
    -------
    NavArrays

    Raises
    ------
    InputError
        For more than MAX_FAULTS faults, a delay beyond MAX_DELAY_STEPS steps, offset_free
        without load offsets, or an estimator state beyond MAX_EST_STATE.
    """
    n = len(sensors)
    base = sensor_batch(sensors, dt)
    feats = np.array([[[getattr(s, c).resolution, getattr(s, c).bias_walk,
                        getattr(s, c).spike_prob, getattr(s, c).spike_std] for c in CHANNELS]
                      for s in sensors], dtype=float).reshape(n, 4, 4)
    dvl = np.array([[float(s.dvl), s.dvl_max_altitude, s.dvl_dropout, float(s.wave_pressure)]
                    for s in sensors], dtype=float).reshape(n, 4)
    farr = np.full((n, MAX_FAULTS, 5), 0.0)
    farr[:, :, 0] = -1.0
    delayed = np.zeros(n, dtype=np.int64)
    for i, fs in enumerate(faults):
        if len(fs) > MAX_FAULTS:
            raise InputError("<argument>", "faults", f"at most {MAX_FAULTS} faults per "
                             "scenario", f"{len(fs)}")
        for j, f in enumerate(fs):
            value = f.value
            if f.kind == "delay":
                steps = round(f.value / dt)
                if steps > MAX_DELAY_STEPS or abs(steps * dt - f.value) > 1e-9 * max(f.value, dt):
                    raise InputError("<argument>", "fault.value", f"a delay of a whole number "
                                     f"of steps dt = {dt} s, at most {MAX_DELAY_STEPS} of them",
                                     repr(f.value))
                value = float(steps)
                delayed[i] = 1
            ch = CHANNELS.index(f.channel) if f.channel in CHANNELS else -1
            farr[i, j] = (FAULT_KINDS.index(f.kind), ch, f.start, f.end, value)
    if estimator is None:
        ep, est0, trim = NoEstimator(), np.zeros(1), np.zeros((3, 2))
        if offset_free:
            raise InputError("<argument>", "offset_free", "an estimator with load offsets "
                             "(kalman, ekf)", "no estimator")
        if not all(s.dvl for s in sensors):
            raise InputError("<argument>", "sensors.dvl", "a DVL, or an estimator (a law "
                             "needs w: the estimator gives it from depth and pitch)",
                             "no DVL and no estimator")
    else:
        ep, est0 = estimator.params, np.ascontiguousarray(estimator.init(), dtype=float)
        if est0.shape[0] > MAX_EST_STATE:
            raise InputError("<argument>", "estimator", f"a state of at most {MAX_EST_STATE} "
                             "numbers", f"{est0.shape[0]}")
        trim = np.zeros((3, 2))
        if offset_free:
            target = getattr(estimator, "trim_target", None)
            if target is None or not estimator.disturbance_states:
                raise InputError("<argument>", "offset_free", "an estimator with load "
                                 "offsets (kalman, ekf)", estimator.name)
            trim = np.array(target, dtype=float, order="C")    # writable: one compiled type
    wv = waves if waves is not None else np.zeros((4, n, 0))
    offsets = bool(estimator is not None and estimator.disturbance_states)
    return NavArrays(base, feats, dvl, farr, delayed, np.ascontiguousarray(wv), ep, est0,
                     bool(offset_free), offsets, trim, np.ascontiguousarray(truth, dtype=float))


def _is_nav(nav) -> bool:
    return getattr(nav, "instance_class", None) is NavArrays


def _has_estimator(nav) -> bool:
    return _is_nav(nav) and getattr(nav.types[6], "instance_class", None) is not NoEstimator


# -- the kernel's calls: in compiled code numba replaces each by the implementation its
# -- overload below picks from the type of ``nav``; in Python (NUMBA_DISABLE_JIT) they pick it
# -- here, from the value.

def nav_start(nav, nb):
    """Set a run's navigation block ``nb`` (zeroed) to its start: the estimator's initial
    state."""
    if isinstance(nav, NavArrays):
        _nav_start_full(nav, nb)


def nav_measure(x, k, dt, seed, nav, i, meas, nb, limits, mission):
    """Step k's samples into the held ``meas`` (module docstring); ``limits`` and
    ``mission`` give the seabed under the vehicle (the DVL's altitude)."""
    if isinstance(nav, NavArrays):
        _measure_full(x, k, dt, seed, nav, i, meas, nb, seabed_depth(x[4], limits, mission))
    else:
        measure(x, k, seed, nav, i, meas)


def nav_estimate(nav, i, t, x, meas, nb, period):
    """The estimator's step before the law (STATUS_OK or STATUS_ESTIMATOR)."""
    if isinstance(nav, NavArrays):
        if not isinstance(nav.estimator, NoEstimator):
            return _estimate_full(nav, i, t, x, meas, nb, period)
        nb[N_FRESH:N_FRESH + 4] = 0.0
    return STATUS_OK


def nav_law_input(nav, meas, nb):
    """(the vector the law reads,): a tuple, as compiled without reference counting a
    function may not return a bare array it made."""
    if isinstance(nav, NavArrays) and not isinstance(nav.estimator, NoEstimator):
        return (nb[N_LAWY:N_LAWY + 4],)
    return (meas,)


def nav_command(nav, nb, u, max_angle):
    """The command after the law: plus the trim's fin with offset_free; kept (within the
    fin's limit) as the estimator's next u."""
    if isinstance(nav, NavArrays) and not isinstance(nav.estimator, NoEstimator):
        return _command_full(nav, nb, u, max_angle)
    return u


def nav_fin(nav, i, t, delta):
    """The servo's fin angle after a jam."""
    return _jam(nav, i, t, delta) if isinstance(nav, NavArrays) else delta


def plant_fin(nav, i, t, delta):
    """The fin angle the plant flies (the servo's plus an offset)."""
    return _offset(nav, i, t, delta) if isinstance(nav, NavArrays) else delta


def nav_record(nav, nb, meas, sample, at):
    """The navigation columns of a log sample, from ``at`` (NAV_LOG_COLUMNS)."""
    if isinstance(nav, NavArrays):
        _record(nav, nb, meas, sample, at)


def nav_finalize(nav, nb, metrics, at, t_last):
    """The navigation metrics into metrics[at:] (NAV_METRIC_NAMES)."""
    if isinstance(nav, NavArrays):
        _finalize(nav, nb, metrics, at, t_last)


@njit(forceinline=True)
def seabed_depth(x_n, limits, mission):
    """The seabed's depth under the vehicle at x_n (m; inf: none): the water's depth of
    ``limits`` (its ``seabed_z`` plus the hull's radius), or a seabed-following mission's
    ground there if shallower."""
    bed = limits.seabed_z + limits.hull_radius
    if mission.kind == MISSION_SEABED:
        ground, _ = profile(mission.xs, mission.zs, x_n)
        bed = min(bed, ground)
    return bed


@njit(forceinline=True)
def _fault_active(faults, i, j, t):
    return faults[i, j, 2] <= t < faults[i, j, 3]


@njit(forceinline=True)
def _nav_start_full(nav, nb):
    e0 = nav.est0
    for r in range(e0.shape[0]):
        nb[N_EST + r] = e0[r]
    nb[N_ACC + A_SETTLE] = -1.0


@njit(forceinline=True)
def _measure_full(x, k, dt, seed, nav, i, meas, nb, bed_depth):
    s = nav.sensors
    t = k * dt
    ring_len = MAX_DELAY_STEPS + 1
    if nav.delayed[i] != 0:
        slot = N_RING + 4 * (k % ring_len)
        for c in range(4):
            nb[slot + c] = x[c]
    for c in range(4):
        period = s.period_steps[i, c]
        if k % period != 0:
            continue
        idx = k // period
        walk = nav.features[i, c, 1]
        if walk > 0.0 and k > 0:
            nb[N_WALK + c] += walk * math.sqrt(period * dt) * standard_normal(seed, _WALK + c,
                                                                              idx)
        if c == 0:
            if nav.dvl[i, 0] == 0.0 or bed_depth - x[3] > nav.dvl[i, 1]:
                continue
            if nav.dvl[i, 2] > 0.0 and uniform(seed, _DROPOUT, idx) < nav.dvl[i, 2]:
                continue
        value = x[c]
        bias = s.bias[i, c] + nb[N_WALK + c]
        dropped = False
        nan = False
        stuck = False
        for j in range(MAX_FAULTS):
            kind = nav.faults[i, j, 0]
            if kind < 0.0:
                break
            if int(nav.faults[i, j, 1]) != c or not _fault_active(nav.faults, i, j, t):
                continue
            kf = int(kind)
            if kf == FK_DROPOUT:
                dropped = True
            elif kf == FK_NAN:
                nan = True
            elif kf == FK_STUCK:
                stuck = True
            elif kf == FK_BIAS:
                bias += nav.faults[i, j, 4]
            elif kf == FK_DELAY:
                d = int(nav.faults[i, j, 4])
                back = k - d if k >= d else 0
                value = nb[N_RING + 4 * (back % ring_len) + c]
        if dropped:
            continue
        if not stuck:
            nb[N_STUCK_ON + c] = 0.0
        if c == 3 and nav.dvl[i, 3] != 0.0:
            head = 0.0
            zc = max(value, 0.0)
            w = nav.waves
            for m in range(w.shape[2]):
                head -= w[0, i, m] * math.exp(-w[2, i, m] * zc) * math.cos(
                    w[2, i, m] * x[4] + w[1, i, m] * t + w[3, i, m])
            value += head
        y = value + bias
        sigma = s.sigma[i, c]
        if sigma > 0.0:
            y += sigma * standard_normal(seed, c, idx)
        p_spike = nav.features[i, c, 2]
        if p_spike > 0.0 and uniform(seed, _SPIKE + c, idx) < p_spike:
            y += nav.features[i, c, 3] * standard_normal(seed, _SPIKE_SIZE + c, idx)
        res = nav.features[i, c, 0]
        if res > 0.0:
            y = res * math.floor(y / res + 0.5)
        if stuck:
            if nb[N_STUCK_ON + c] == 0.0:       # the value before the fault, or this one
                nb[N_STUCK_ON + c] = 1.0         # when the channel had none yet
                nb[N_STUCK + c] = meas[c] if nb[N_SEEN + c] != 0.0 else y
            y = nb[N_STUCK + c]
        if nan or not math.isfinite(y):
            nb[N_ACC + A_REJECTED] += 1.0
            continue
        meas[c] = y
        nb[N_FRESH + c] = 1.0
        nb[N_SEEN + c] = 1.0


@njit(forceinline=True)
def _nees(a, e):
    """e^T P^-1 e for the 4x4 covariance P in ``a`` (from OUT_P, row by row), by the
    Cholesky factor P = L L^T written out; -1 when P is not positive definite."""
    p = OUT_P
    if not a[p] > 0.0:
        return -1.0
    l00 = math.sqrt(a[p + 0])
    l10 = a[p + 4] / l00
    l20 = a[p + 8] / l00
    l30 = a[p + 12] / l00
    d11 = a[p + 5] - l10 * l10
    if not d11 > 0.0:
        return -1.0
    l11 = math.sqrt(d11)
    l21 = (a[p + 9] - l20 * l10) / l11
    l31 = (a[p + 13] - l30 * l10) / l11
    d22 = a[p + 10] - l20 * l20 - l21 * l21
    if not d22 > 0.0:
        return -1.0
    l22 = math.sqrt(d22)
    l32 = (a[p + 14] - l30 * l20 - l31 * l21) / l22
    d33 = a[p + 15] - l30 * l30 - l31 * l31 - l32 * l32
    if not d33 > 0.0:
        return -1.0
    l33 = math.sqrt(d33)
    y0 = e[0] / l00
    y1 = (e[1] - l10 * y0) / l11
    y2 = (e[2] - l20 * y0 - l21 * y1) / l22
    y3 = (e[3] - l30 * y0 - l31 * y1 - l32 * y2) / l33
    return y0 * y0 + y1 * y1 + y2 * y2 + y3 * y3


@njit(forceinline=True)
def _estimate_full(nav, i, t, x, meas, nb, period):
    fresh = view(nb, N_FRESH, 4)
    out = view(nb, N_OUT, EST_OUT)
    info = view(nb, N_INFO, EST_INFO_SIZE)
    state = view(nb, N_EST, nav.est0.shape[0])
    estimator_step(nav.estimator, meas, fresh, nb[N_CMD], period, state, out, info)
    for c in range(4):
        fresh[c] = 0.0
    acc = N_ACC
    for r in range(6):
        if not math.isfinite(out[r]):
            nb[acc + A_NONFINITE] = 1.0
            return STATUS_ESTIMATOR
    if not math.isnan(info[2]) and not math.isfinite(info[2]):
        nb[acc + A_NONFINITE] = 1.0
        return STATUS_ESTIMATOR
    e0, e1, e2, e3 = out[0] - x[0], out[1] - x[1], out[2] - x[2], out[3] - x[3]
    nb[acc + A_E2_W] += e0 * e0
    nb[acc + A_E2_Q] += e1 * e1
    nb[acc + A_E2_TH] += e2 * e2
    nb[acc + A_E2_Z] += e3 * e3
    nb[acc + A_N] += 1.0
    if not math.isnan(out[OUT_P]):
        ly = view(nb, N_LAWY, 4)
        ly[0], ly[1], ly[2], ly[3] = e0, e1, e2, e3
        q = _nees(out, ly)
        if q >= 0.0:
            nb[acc + A_NEES] += q
            nb[acc + A_N_NEES] += 1.0
    if info[1] > 0.0 and not math.isnan(info[0]):
        nb[acc + A_NIS] += info[0]
        nb[acc + A_DOF] += info[1]
        nb[acc + A_N_NIS] += 1.0
    nb[acc + A_REJECTED] += info[3]
    true_dz = nav.truth[i, 0]
    if abs(out[4] - true_dz) > max(SETTLE_SHARE * abs(true_dz), SETTLE_FLOOR):
        nb[acc + A_SETTLE] = t + period          # inside from the next step, at the earliest
        nb[acc + A_OUT_NOW] = 1.0
    else:
        nb[acc + A_OUT_NOW] = 0.0
    ly = view(nb, N_LAWY, 4)
    if nav.offset_free:
        tr = nav.trim
        w_ss = tr[0, 0] * out[4] + tr[0, 1] * out[5]
        th_ss = tr[1, 0] * out[4] + tr[1, 1] * out[5]
        nb[N_CMD + 1] = tr[2, 0] * out[4] + tr[2, 1] * out[5]
        ly[0], ly[1], ly[2], ly[3] = out[0] - w_ss, out[1], out[2] - th_ss, out[3]
    else:
        ly[0], ly[1], ly[2], ly[3] = out[0], out[1], out[2], out[3]
    return STATUS_OK


@njit(forceinline=True)
def _command_full(nav, nb, u, max_angle):
    v = u + nb[N_CMD + 1] if nav.offset_free else u
    nb[N_CMD] = min(max(v, -max_angle), max_angle) if math.isfinite(v) else nb[N_CMD]
    return v


@njit(forceinline=True)
def _jam(nav, i, t, delta):
    out = delta
    for j in range(MAX_FAULTS):
        kind = nav.faults[i, j, 0]
        if kind < 0.0:
            break
        if int(kind) == FK_FIN_JAM and _fault_active(nav.faults, i, j, t):
            out = nav.faults[i, j, 4]
    return out


@njit(forceinline=True)
def _offset(nav, i, t, delta):
    out = delta
    for j in range(MAX_FAULTS):
        kind = nav.faults[i, j, 0]
        if kind < 0.0:
            break
        if int(kind) == FK_FIN_OFFSET and _fault_active(nav.faults, i, j, t):
            out += nav.faults[i, j, 4]
    return out


@njit(forceinline=True)
def _record(nav, nb, meas, sample, at):
    sample[at] = meas[0]
    sample[at + 1] = meas[1]
    sample[at + 2] = meas[2]
    for r in range(6):
        sample[at + 3 + r] = nb[N_OUT + r]
    sample[at + 9] = nb[N_INFO]
    sample[at + 10] = nb[N_INFO + 2]


@njit(forceinline=True)
def _finalize(nav, nb, metrics, at, t_last):
    a = N_ACC
    n = nb[a + A_N]
    nan = math.nan
    for r in range(4):
        metrics[at + r] = math.sqrt(nb[a + r] / n) if n > 0 else nan
    metrics[at + 4] = nb[a + A_NEES] / nb[a + A_N_NEES] if nb[a + A_N_NEES] > 0 else nan
    n_nis = nb[a + A_N_NIS]
    metrics[at + 5] = nb[a + A_NIS] / n_nis if n_nis > 0 else nan
    metrics[at + 6] = nb[a + A_DOF] / n_nis if n_nis > 0 else nan
    settle = nb[a + A_SETTLE]
    metrics[at + 7] = nan if n == 0 or not nav.offsets else (
        math.inf if nb[a + A_OUT_NOW] != 0.0 else max(settle, 0.0))
    metrics[at + 8] = nb[a + A_REJECTED]
    metrics[at + 9] = n
    metrics[at + 10] = n_nis
    metrics[at + 11] = nb[a + A_N_NEES]


@overload(nav_start, inline="always")
def _nav_start_typed(nav, nb):
    if not _is_nav(nav):
        return lambda nav, nb: None
    return lambda nav, nb: _nav_start_full(nav, nb)


@overload(nav_measure, inline="always")
def _nav_measure_typed(x, k, dt, seed, nav, i, meas, nb, limits, mission):
    if _is_nav(nav):
        def full(x, k, dt, seed, nav, i, meas, nb, limits, mission):
            _measure_full(x, k, dt, seed, nav, i, meas, nb, seabed_depth(x[4], limits, mission))
        return full

    def plain(x, k, dt, seed, nav, i, meas, nb, limits, mission):
        measure(x, k, seed, nav, i, meas)
    return plain


@overload(nav_estimate, inline="always")
def _nav_estimate_typed(nav, i, t, x, meas, nb, period):
    if _has_estimator(nav):
        return lambda nav, i, t, x, meas, nb, period: _estimate_full(nav, i, t, x, meas, nb,
                                                                     period)
    if _is_nav(nav):
        def clear(nav, i, t, x, meas, nb, period):
            for c in range(4):
                nb[N_FRESH + c] = 0.0
            return STATUS_OK
        return clear
    return lambda nav, i, t, x, meas, nb, period: STATUS_OK


@overload(nav_law_input, inline="always")
def _nav_law_input_typed(nav, meas, nb):
    if _has_estimator(nav):
        return lambda nav, meas, nb: (view(nb, N_LAWY, 4),)
    return lambda nav, meas, nb: (meas,)


@overload(nav_command, inline="always")
def _nav_command_typed(nav, nb, u, max_angle):
    if _has_estimator(nav):
        return lambda nav, nb, u, max_angle: _command_full(nav, nb, u, max_angle)
    return lambda nav, nb, u, max_angle: u


@overload(nav_fin, inline="always")
def _nav_fin_typed(nav, i, t, delta):
    if not _is_nav(nav):
        return lambda nav, i, t, delta: delta

    return lambda nav, i, t, delta: _jam(nav, i, t, delta)


@overload(plant_fin, inline="always")
def _plant_fin_typed(nav, i, t, delta):
    if not _is_nav(nav):
        return lambda nav, i, t, delta: delta

    return lambda nav, i, t, delta: _offset(nav, i, t, delta)


@overload(nav_record, inline="always")
def _nav_record_typed(nav, nb, meas, sample, at):
    if not _is_nav(nav):
        return lambda nav, nb, meas, sample, at: None

    return lambda nav, nb, meas, sample, at: _record(nav, nb, meas, sample, at)


@overload(nav_finalize, inline="always")
def _nav_finalize_typed(nav, nb, metrics, at, t_last):
    if not _is_nav(nav):
        return lambda nav, nb, metrics, at, t_last: None

    return lambda nav, nb, metrics, at, t_last: _finalize(nav, nb, metrics, at, t_last)
