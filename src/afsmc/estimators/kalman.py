"""The linear Kalman filter of the depth plane, with load-offset states, as a compiled step.

The filter's model is the discrete one of :func:`afsmc.design.kalman_design`: the state
s = [w, q, theta, z, dZ, dM] (dZ, dM: the heave-force and pitch-moment offsets, random walks),

    s_k+1 = Ad s_k + Bd u_k + v_k,   v ~ N(0, Qd),
    y_k,c = s_k,c + e_k,c,           e ~ N(0, R_c),   c in {w, q, theta, z},

with the channels that have a new sample at step k (``fresh``). A step predicts
(KF-P: s <- Ad s + Bd u, P <- Ad P Ad^T + Qd) and then takes the new samples one at a time,
a scalar update each (KF-U: nu = y_c - s_c, S = P_cc + R_c, K = P e_c / S, s <- s + K nu,
P <- P - K S K^T), which for a diagonal R is the joint update (Bar-Shalom, Li & Kirubarajan,
"Estimation with Applications to Tracking and Navigation", 2001, sec. 5.2; tested). A sample
whose nu^2 / S exceeds ``gate`` (a chi-square quantile, 1 degree of freedom) is refused and
counted: a pressure spike does not pull the estimate. A channel is refused at most
:data:`MAX_REFUSED_IN_A_ROW` times in a row: a persistent jump (a bias step, a truth the
model did not foresee) is taken, not flown blind. The first step starts
the filter from its samples (P0 on the channels not sampled).

The NIS of a step is the sum of nu^2 / S over the samples taken (chi-square with their number
of degrees of freedom for a consistent filter; the scalar innovations of sequential updates
are independent).

The start from the samples, the updates (KF-U) and the output are compiled helpers
(:func:`start_from_samples`, :func:`scalar_updates`, :func:`write_estimate`) that the
extended filter (:mod:`afsmc.estimators.ekf`), whose measurement model is the same, runs too.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..design.kalman import KalmanDesign, KalmanNoise, kalman_design
from ..errors import InputError
from ..jit import njit
from ..models import LinearModel
from .contract import OUT_P, Estimator, register_estimator

N_S = 6
#: The state vector: started flag, s (6), P (6x6), then the step's work space (6x6 and 6).
S_FLAG, S_X, S_P, S_T, S_V = 0, 1, 1 + N_S, 1 + N_S + N_S * N_S, 1 + N_S + 2 * N_S * N_S
#: ... and the number of samples of each channel refused in a row.
S_RUN = S_V + N_S
STATE_SIZE = S_RUN + 4
#: A channel's samples are refused at most this many times in a row: the next is taken
#: whatever its innovation (a filter that refused every sample after a jump of the truth
#: would fly blind).
MAX_REFUSED_IN_A_ROW = 3
#: The default innovation gate: the chi-square(1) quantile of 1 - 1e-6 (a consistent filter
#: refuses one good sample in a million).
DEFAULT_GATE = 23.928


class KalmanParams(NamedTuple):
    """The compiled filter's parameters (:class:`KalmanFilter`)."""

    Ad: np.ndarray      # (6, 6)
    Bd: np.ndarray      # (6,)
    Qd: np.ndarray      # (6, 6)
    R: np.ndarray       # (4,) measurement variances
    P0: np.ndarray      # (6,) initial variances of the states not sampled at the start
    gate: float         # innovation gate on nu^2 / S (inf: none)


@njit(forceinline=True)
def start_from_samples(P0, R, y, fresh, state, s_x, s_p):
    """The first step of a filter on the state s = [w, q, theta, z, dZ, dM] kept in ``state``
    (the estimate from ``s_x``, its covariance, 6x6 row by row, from ``s_p``): s = 0 with the
    variances ``P0``, then each channel with a sample (``fresh``) set to it, with the variance
    ``R`` of its measurement. Shared by :func:`kalman_step` and the EKF's step."""
    for r in range(N_S):
        state[s_x + r] = 0.0
        for c in range(N_S):
            state[s_p + r * N_S + c] = 0.0
        state[s_p + r * N_S + r] = P0[r]
    for c in range(4):
        if fresh[c] != 0.0:
            state[s_x + c] = y[c]
            state[s_p + c * N_S + c] = R[c]


@njit(forceinline=True)
def scalar_updates(R, gate, y, fresh, state, s_x, s_p, s_v, s_run):
    """(KF-U) of the module docstring: the fresh samples ``y`` of channels 0..3 taken one at a
    time into the estimate (``state`` from ``s_x``) and its covariance (from ``s_p``), the
    innovation gate and the refusal runs (from ``s_run``, one count per channel) applied;
    ``s_v``: 6 floats of work space (the gain). Returns (nis, dof, rejected). Shared by
    :func:`kalman_step` and the EKF's step (the same update on either model)."""
    nis = 0.0
    dof = 0.0
    rejected = 0.0
    for ch in range(4):
        if fresh[ch] == 0.0:
            continue
        nu = y[ch] - state[s_x + ch]
        S = state[s_p + ch * N_S + ch] + R[ch]
        if not math.isfinite(nu):
            rejected += 1.0
            continue
        if not (nu * nu <= gate * S) and state[s_run + ch] < MAX_REFUSED_IN_A_ROW:
            rejected += 1.0
            state[s_run + ch] += 1.0
            continue
        state[s_run + ch] = 0.0
        nis += nu * nu / S
        dof += 1.0
        for r in range(N_S):
            state[s_v + r] = state[s_p + r * N_S + ch] / S          # K
        for r in range(N_S):
            state[s_x + r] += state[s_v + r] * nu
        for r in range(N_S):
            for c in range(r, N_S):
                p = state[s_p + r * N_S + c] - state[s_v + r] * state[s_v + c] * S
                state[s_p + r * N_S + c] = p
                state[s_p + c * N_S + r] = p
    return nis, dof, rejected


@njit(forceinline=True)
def write_estimate(state, s_x, s_p, nis, dof, rejected, out, info):
    """``out`` (the estimate from ``s_x``, the [w, q, theta, z] block of the covariance from
    ``s_p``) and ``info`` (nis, dof, the covariance's trace, rejected) of a step of a filter
    on s = [w, q, theta, z, dZ, dM]. Shared by :func:`kalman_step` and the EKF's step."""
    trace = 0.0
    for r in range(N_S):
        out[r] = state[s_x + r]
        trace += state[s_p + r * N_S + r]
    for r in range(4):
        for c in range(4):
            out[OUT_P + r * 4 + c] = state[s_p + r * N_S + c]
    info[0] = nis
    info[1] = dof
    info[2] = trace
    info[3] = rejected


@register_estimator(KalmanParams)
@njit(forceinline=True)
def kalman_step(ep, y, fresh, u, dt, state, out, info):
    """One step of the filter (module docstring): predict over the last period with the fin
    ``u``, then the scalar updates of the fresh samples; writes ``out`` and ``info``."""
    nis = 0.0
    dof = 0.0
    rejected = 0.0
    if state[S_FLAG] == 0.0:
        start_from_samples(ep.P0, ep.R, y, fresh, state, S_X, S_P)
        state[S_FLAG] = 1.0
    else:
        x = state[S_X:S_X + N_S]
        v = state[S_V:S_V + N_S]
        for r in range(N_S):                       # (KF-P) s <- Ad s + Bd u
            acc = ep.Bd[r] * u
            for c in range(N_S):
                acc += ep.Ad[r, c] * x[c]
            v[r] = acc
        for r in range(N_S):
            x[r] = v[r]
        for r in range(N_S):                       # T = Ad P
            for c in range(N_S):
                acc = 0.0
                for m in range(N_S):
                    acc += ep.Ad[r, m] * state[S_P + m * N_S + c]
                state[S_T + r * N_S + c] = acc
        for r in range(N_S):                       # P = T Ad^T + Qd, symmetric
            for c in range(r, N_S):
                acc = ep.Qd[r, c]
                for m in range(N_S):
                    acc += state[S_T + r * N_S + m] * ep.Ad[c, m]
                state[S_P + r * N_S + c] = acc
                state[S_P + c * N_S + r] = acc
        nis, dof, rejected = scalar_updates(ep.R, ep.gate, y, fresh, state, S_X, S_P, S_V,
                                            S_RUN)  # (KF-U)
    write_estimate(state, S_X, S_P, nis, dof, rejected, out, info)


def _positive(value, key: str, source: str = "<argument>") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not (math.isfinite(value) and value > 0):
        raise InputError(source, key, "a finite number > 0", repr(value))
    return float(value)


#: The default standard deviations of the initial estimate of [w, q, theta, z, dZ, dM]
#: (m/s, rad/s, rad, m, N, N m) on the channels not sampled at the start.
DEFAULT_INITIAL_STD = (0.5, 0.2, 0.2, 5.0, 50.0, 20.0)


def filter_settings(dt, initial_std, gate) -> tuple[float, np.ndarray, float]:
    """The settings every Kalman filter on s = [w, q, theta, z, dZ, dM] shares, checked: its
    period, the standard deviations of its initial estimate and its innovation gate.

    Parameters
    ----------
    dt : float
        The filter's period (s), finite and > 0.
    initial_std : sequence of 6 floats
        Standard deviations of the initial estimate, finite and > 0.
    gate : float
        The innovation gate on nu^2 / S, > 0 (inf: no gate).

    Returns
    -------
    dt : float
    std : ndarray (6,)
    gate : float

    Raises
    ------
    InputError
        Naming the key (``dt``, ``initial_std``, ``gate``) of a setting out of range.
    """
    dt = _positive(dt, "dt")
    std = np.array(initial_std, dtype=float).reshape(-1)
    if std.shape != (N_S,) or not np.all(np.isfinite(std)) or np.any(std <= 0):
        raise InputError("<argument>", "initial_std", "6 finite numbers > 0",
                         repr(initial_std))
    if isinstance(gate, bool) or not isinstance(gate, (int, float)) or \
            math.isnan(gate) or gate <= 0:
        raise InputError("<argument>", "gate", "a number > 0 (inf: no gate)", repr(gate))
    return dt, std, float(gate)


def noise_settings(noise: KalmanNoise) -> dict:
    """The fields of a :class:`~afsmc.design.KalmanNoise` as a plain dict (for ``describe``).

    Parameters
    ----------
    noise : KalmanNoise

    Returns
    -------
    dict
        Field name -> value.
    """
    return {k: getattr(noise, k) for k in noise.__dataclass_fields__}


class KalmanFilter(Estimator):
    """The linear Kalman filter on the depth-plane model with load offsets (module docstring).

    Parameters
    ----------
    model : LinearModel
        The design model (:func:`afsmc.models.linear_model` at the run's speed).
    dt : float
        The filter's period (s): the controller's.
    noise : KalmanNoise, optional
        The filter's noise model (its process noise and measurement variances;
        :class:`afsmc.design.KalmanNoise`).
    initial_std : sequence of 6 floats, optional
        Standard deviations of the initial estimate of [w, q, theta, z, dZ, dM] for the
        channels not sampled at the start (default 0.5 m/s, 0.2 rad/s, 0.2 rad, 5 m,
        50 N, 20 N m).
    gate : float, optional
        The innovation gate on nu^2 / S (default :data:`DEFAULT_GATE`; inf: no gate).

    Raises
    ------
    InputError
        For settings out of range.
    DesignError
        From :func:`afsmc.design.kalman_design`.
    """

    name = "kalman"
    disturbance_states = True

    def __init__(self, model: LinearModel, dt: float, noise: KalmanNoise | None = None,
                 initial_std=DEFAULT_INITIAL_STD, gate: float = DEFAULT_GATE):
        if not isinstance(model, LinearModel):
            raise InputError("<argument>", "model", "a LinearModel (afsmc.models."
                             "linear_model)", type(model).__name__)
        dt, std, gate = filter_settings(dt, initial_std, gate)
        self.design: KalmanDesign = kalman_design(model, dt, noise or KalmanNoise())
        d = self.design
        self._dt = dt
        self.gate = float(gate)
        self.initial_std = tuple(std.tolist())
        self._params = KalmanParams(np.ascontiguousarray(d.Ad), np.ascontiguousarray(d.Bd),
                                    np.ascontiguousarray(d.Qd), np.ascontiguousarray(d.R),
                                    std ** 2, float(gate))

    @property
    def dt(self) -> float:
        """The filter's period (s)."""
        return self._dt

    @property
    def params(self) -> KalmanParams:
        """The compiled step's parameters."""
        return self._params

    @property
    def state_size(self) -> int:
        """Length of the state vector (flag, estimate, covariance, work space)."""
        return STATE_SIZE

    @property
    def trim_target(self) -> np.ndarray:
        """G_trim (3x2) of the design: [w_ss, theta_ss, u_ss] = G_trim [dZ, dM]."""
        return self.design.G_trim

    def describe(self) -> dict:
        """The filter's type, period, noise model, initial deviations and gate.

        Returns
        -------
        dict
        """
        n = self.design.noise
        return {"type": self.name, "dt": self.dt, "gate": self.gate,
                "initial_std": list(self.initial_std),
                "noise": noise_settings(n)}

