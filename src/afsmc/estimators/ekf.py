"""An extended Kalman filter on the nonlinear vertical-plane model, with load-offset states, as
a compiled step.

**Model.** The state is the linear filter's (:mod:`afsmc.estimators.kalman`),
s = [w, q, theta, z, dZ, dM], and so is the meaning of the offsets: dZ, dM are the constant
heave force (N) and pitch moment (N m) that the model of a neutrally buoyant vehicle
(W = B, x_G W = x_B B) lacks in level flight, random walks. The motion is that of
:func:`afsmc.models.nonlinear.nonlinear_rhs` with the vehicle's own coefficients at the speed
U, the fin u held over the period, no waves and no current; the offsets enter as its
external loads, less the constant part of the vehicle's hydrostatics, which they stand for:

    [w, q, theta, z]' = f(w, q, theta, u; Z_ext = dZ - (W - B), M_ext = dM + (x_G W - x_B B)),
    dZ' = n_Z,   dM' = n_M                                                        (EKF-1)

so that the heave force is dZ + (W - B)(cos(theta) - 1) + ... and the pitch moment
dM - (x_G W - x_B B)(cos(theta) - 1) - (z_G W - z_B B) sin(theta) + ...: at theta = 0 the
offsets are the whole constant loads, dZ = Z0 + W - B and dM = M0 - (x_G W - x_B B) for a
disturbance's constant Z0, M0 (what :func:`afsmc.sim.simulate.load_offsets` calls the truth
for dZ), and in level flight at the origin the model is the linear filter's, eq. (4) with
(KF-1). z and the horizontal position do not enter f.

**Prediction** over the period dt, from the a-posteriori estimate s+:

    s- = Phi(s+, u),   Phi: (EKF-1) integrated by classical RK4 in n = ceil(dt / h_max)
         substeps of dt / n, h_max = :data:`MAX_SUBSTEP` (2 substeps at 10 Hz)     (EKF-2)

    P- = F P+ F^T + Qd,   F = dPhi/ds at s+                                          (EKF-3)

F is the Jacobian of the map (EKF-2) itself, by forward differences in compiled code:
column j is (Phi(s+ + h_j e_j) - Phi(s+)) / h_j, h_j = :data:`FD_STEP` max(1, |s_j|) (SI
units), for j in {w, q, theta, dZ, dM}; the column of z is e_z and the rows of dZ, dM are
those of I (Phi does not depend on z and keeps the offsets). The differences are taken of the
increments Phi(s) - s, integrated from 0, so that rounding is relative to the change over a
period, not to the depth. h_j = 1e-8 balances the truncation (h_j times the second
derivatives) against the rounding (1e-16 / h_j of the state): F to about 2e-8 of its largest
entry on REMUS (central differences reach 1e-11 for nearly twice the evaluations: a
precision the covariance has no use for); the kinks of the cross-flow drag (w|w|, q|q| at
w = 0, q = 0) cost about h_j |M_qq| dt / (I_yy - M_qdot), 2e-8 too.

Why not expm(Ac dt) of the continuous Jacobian at s+ (Ac from
:func:`afsmc.models.nonlinear.nonlinear_jacobian`, ported to compiled code)? That F freezes
the Jacobian over the period: on REMUS it differs from the Jacobian of the flow by 0.2 % of F
in level flight under a 7 N load and by 2-6 % at |q| = 0.05-0.3 rad/s, where the differences
of the map differ from it by RK4's truncation (2e-6 to 1e-3); the mean is propagated by the
map, so its error is propagated by the map's Jacobian; and the model's derivatives are not
written a second time.
Tested: F equals the Jacobian of the same RK4 map from nonlinear_jacobian (RK4 on the
variational equation Phi' = Ac(x(t)) Phi) to 1e-6; at an equilibrium (q = 0, w' = q' = 0),
where the Jacobian is constant along the flow, F equals expm(Ac dt) to 1e-5 (to 1e-6 with 16
substeps). The cost: 6 evaluations of the map per step (48 of the right-hand side at
10 Hz); a run with the EKF costs about 1.7 times one with the linear filter (5.1 against
3.0 ms of CPU per 120 s flown, REMUS at 10 Hz, plant step 0.01 s).

Qd is the linear filter's (KF-4), Van Loan's discretisation of Qc at the linearisation about
the origin (:func:`afsmc.design.kalman_design` of :func:`afsmc.models.linear_model` at U),
held constant: the process noise enters w', q' and the offsets directly (KF-2), so that Qd
depends on the state only through the O(dt^2) terms of Ac, small beside the tuning of its
densities.

**Measurement update**: (KF-U) of the linear filter, the same compiled code
(:func:`afsmc.estimators.kalman.scalar_updates`): H = [I4, 0] is linear, the fresh samples
are taken one at a time, refused beyond the gate at most
:data:`~afsmc.estimators.kalman.MAX_REFUSED_IN_A_ROW` times in a row; the first step starts
from the samples (:func:`~afsmc.estimators.kalman.start_from_samples`).

**Trim target**: the linear one, G_trim of (KF-8) for :func:`afsmc.models.linear_model` at U
(``offset_free`` flies about it): to first order in the offsets, the nonlinear trim's.
"""
from __future__ import annotations

import math
import numbers
from typing import NamedTuple

import numpy as np

from ..design.kalman import KalmanDesign, KalmanNoise, kalman_design
from ..errors import InputError
from ..jit import njit
from ..models import linear_model
from ..models.nonlinear import coefficient_vector, nonlinear_rhs
from ..params import VehicleParams
from .contract import Estimator, register_estimator
from .kalman import (DEFAULT_GATE, DEFAULT_INITIAL_STD, N_S, filter_settings, noise_settings,
                     scalar_updates, start_from_samples, write_estimate)

#: The longest RK4 substep of the prediction (EKF-2), s.
MAX_SUBSTEP = 0.05
#: The relative step of the forward differences of F (EKF-3).
FD_STEP = 1e-8
#: The columns of F that are not those of I: w, q, theta, dZ, dM (z's is e_z).
N_COL = 5
#: The state vector: started flag, s (6), P (6x6), the refusal runs (4), the rows w, q,
#: theta, z of F in the columns w, q, theta, dZ, dM (4x5), then 24 floats of work space
#: (the prediction's right-hand side arguments and increments; then T = F P, rows w..z; then
#: the gain of an update).
S_FLAG, S_X, S_P = 0, 1, 1 + N_S
S_RUN = S_P + N_S * N_S
S_F = S_RUN + 4
S_W = S_F + 4 * N_COL
STATE_SIZE = S_W + 4 * N_S
#: Where the prediction keeps its vectors in the work space: the right-hand side's state and
#: slope (5 each) and the mean's increment (4).
W_XS, W_DX, W_MEAN = S_W, S_W + 5, S_W + 10


class EkfParams(NamedTuple):
    """The compiled filter's parameters (:class:`ExtendedKalmanFilter`)."""

    coef: np.ndarray     # the vehicle's coefficients at U (models.nonlinear.coefficient_vector)
    net_weight: float    # W - B (N)
    net_moment: float    # x_G W - x_B B (N m)
    substeps: int        # RK4 substeps per period (EKF-2)
    fd_step: float       # FD_STEP
    Qd: np.ndarray       # (6, 6) discrete process noise (KF-4)
    R: np.ndarray        # (4,) measurement variances
    P0: np.ndarray       # (6,) initial variances of the states not sampled at the start
    gate: float          # innovation gate on nu^2 / S (inf: none)


@njit(forceinline=True)
def one_period(ep, w, q, th, dz, dm, u, dt, xs, dx):
    """The increments (Delta w, Delta q, Delta theta, Delta z) of (EKF-2) over ``dt`` from
    (w, q, th) with the offsets dz, dm and the fin u held: classical RK4 in ``ep.substeps``
    substeps; ``xs``, ``dx``: 5 floats each of work space (the right-hand side's arguments).
    The increments are summed from 0 (not from the state), so that their rounding is
    relative to themselves."""
    n = ep.substeps
    h = dt / n
    z_ext = dz - ep.net_weight
    m_ext = dm + ep.net_moment
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    xs[3] = 0.0          # z and x_n do not enter the right-hand side
    xs[4] = 0.0
    for _ in range(n):
        k0 = 0.0
        k1 = 0.0
        k2 = 0.0
        b0 = 0.0
        b1 = 0.0
        b2 = 0.0
        b3 = 0.0
        for stage in range(4):          # one call site: the right-hand side compiled once
            c = 0.0 if stage == 0 else (h if stage == 3 else 0.5 * h)
            xs[0] = (w + a0) + c * k0
            xs[1] = (q + a1) + c * k1
            xs[2] = (th + a2) + c * k2
            nonlinear_rhs(xs, u, ep.coef, 0, z_ext, m_ext, 0.0, dx)
            k0, k1, k2 = dx[0], dx[1], dx[2]
            g = 1.0 if (stage == 0 or stage == 3) else 2.0
            b0 += g * k0
            b1 += g * k1
            b2 += g * k2
            b3 += g * dx[3]
        a0 += h / 6.0 * b0
        a1 += h / 6.0 * b1
        a2 += h / 6.0 * b2
        a3 += h / 6.0 * b3
    return a0, a1, a2, a3


@njit(forceinline=True)
def _f_entry(state, r, c):
    """F[r, c] of (EKF-3), from its stored block (rows w..z, columns w, q, theta, dZ, dM)."""
    if r >= 4:
        return 1.0 if r == c else 0.0
    if c == 3:
        return 1.0 if r == 3 else 0.0
    return state[S_F + r * N_COL + (c if c < 3 else c - 1)]


@njit(forceinline=True)
def ekf_predict(ep, u, dt, state):
    """(EKF-2) and (EKF-3) in place: the estimate s+ (``state`` from S_X) becomes s-, its
    covariance P+ (from S_P) P-, and F is left in the state (from S_F, :func:`_f_entry`).

    Compiled (numba); returns nothing.

    Parameters
    ----------
    ep : EkfParams
        The filter's parameters.
    u : float
        The fin angle held over the period (rad).
    dt : float
        The period (s).
    state : ndarray (STATE_SIZE,)
        The filter's state vector (module constants ``S_*``).
    """
    x = state[S_X:S_X + N_S]
    xs = state[W_XS:W_XS + 5]
    dx = state[W_DX:W_DX + 5]
    for k in range(N_COL + 1):          # k = 0: the mean; then one column of F each
        j = k - 1
        pw, pq, pth, pdz, pdm = x[0], x[1], x[2], x[4], x[5]
        span = 0.0
        if k > 0:
            s_j = x[j if j < 3 else j + 1]
            v = s_j + ep.fd_step * max(1.0, abs(s_j))
            span = v - s_j                           # the step as rounded (exact)
            if j == 0:
                pw = v
            elif j == 1:
                pq = v
            elif j == 2:
                pth = v
            elif j == 3:
                pdz = v
            else:
                pdm = v
        d0, d1, d2, d3 = one_period(ep, pw, pq, pth, pdz, pdm, u, dt, xs, dx)
        if k == 0:
            state[W_MEAN], state[W_MEAN + 1], state[W_MEAN + 2], state[W_MEAN + 3] = \
                d0, d1, d2, d3
        else:
            state[S_F + j] = (d0 - state[W_MEAN]) / span
            state[S_F + N_COL + j] = (d1 - state[W_MEAN + 1]) / span
            state[S_F + 2 * N_COL + j] = (d2 - state[W_MEAN + 2]) / span
            state[S_F + 3 * N_COL + j] = (d3 - state[W_MEAN + 3]) / span
    for r in range(3):                           # F = I + d(increment)/ds
        state[S_F + r * N_COL + r] += 1.0
    for r in range(4):                           # (EKF-2) s- = s+ + increment
        x[r] += state[W_MEAN + r]
    for r in range(4):                           # T = F P, rows w..z (rows dZ, dM: P's)
        for c in range(N_S):
            acc = 0.0
            for m in range(N_S):
                acc += _f_entry(state, r, m) * state[S_P + m * N_S + c]
            state[S_W + r * N_S + c] = acc
    for r in range(N_S):                         # (EKF-3) P = T F^T + Qd, symmetric
        for c in range(r, N_S):
            acc = ep.Qd[r, c]
            if r < 4:
                for m in range(N_S):
                    acc += state[S_W + r * N_S + m] * _f_entry(state, c, m)
            else:                                # rows and columns dZ, dM: F is I there
                acc += state[S_P + r * N_S + c]
            state[S_P + r * N_S + c] = acc
            state[S_P + c * N_S + r] = acc


def jacobian_in(state) -> np.ndarray:
    """F of (EKF-3) as the last prediction left it in a filter's state vector.

    Parameters
    ----------
    state : ndarray (STATE_SIZE,)
        The state vector after :func:`ekf_predict` (or a step that predicted).

    Returns
    -------
    ndarray (6, 6)
    """
    return np.array([[_f_entry.py_func(state, r, c) for c in range(N_S)]
                     for r in range(N_S)])


@register_estimator(EkfParams)
@njit(forceinline=True)
def ekf_step(ep, y, fresh, u, dt, state, out, info):
    """One step of the filter (module docstring): predict over the last period with the fin
    ``u`` (EKF-2, EKF-3), then the scalar updates of the fresh samples; writes ``out`` and
    ``info``."""
    nis = 0.0
    dof = 0.0
    rejected = 0.0
    if state[S_FLAG] == 0.0:
        start_from_samples(ep.P0, ep.R, y, fresh, state, S_X, S_P)
        state[S_FLAG] = 1.0
    else:
        ekf_predict(ep, u, dt, state)
        nis, dof, rejected = scalar_updates(ep.R, ep.gate, y, fresh, state, S_X, S_P, S_W,
                                            S_RUN)
    write_estimate(state, S_X, S_P, nis, dof, rejected, out, info)


def _speed(U) -> float:
    if isinstance(U, bool) or not isinstance(U, numbers.Real) or \
            not (math.isfinite(U) and U > 0):
        raise InputError("<argument>", "U", "a finite forward speed > 0 m/s", repr(U))
    return float(U)


class ExtendedKalmanFilter(Estimator):
    """The extended Kalman filter on the nonlinear vertical-plane model with load offsets
    (module docstring).

    Parameters
    ----------
    params : VehicleParams
        The vehicle whose nonlinear model (:mod:`afsmc.models.nonlinear`) the filter
        predicts with.
    U : float
        The forward speed of that model (m/s), finite and > 0: the run's.
    dt : float
        The filter's period (s): the controller's.
    noise : KalmanNoise, optional
        The filter's noise model (its process noise and measurement variances;
        :class:`afsmc.design.KalmanNoise`), as the linear filter's.
    initial_std : sequence of 6 floats, optional
        Standard deviations of the initial estimate of [w, q, theta, z, dZ, dM] for the
        channels not sampled at the start (default 0.5 m/s, 0.2 rad/s, 0.2 rad, 5 m,
        50 N, 20 N m, the linear filter's).
    gate : float, optional
        The innovation gate on nu^2 / S (default
        :data:`~afsmc.estimators.kalman.DEFAULT_GATE`; inf: no gate).

    Raises
    ------
    InputError
        Naming the key (``params``, ``U``, ``dt``, ``noise``, ``initial_std``, ``gate``) of
        a setting out of range.
    DesignError
        From :func:`afsmc.design.kalman_design` (the linearisation about the origin, of which
        the filter takes Qd and the trim target).
    """

    name = "ekf"
    disturbance_states = True

    def __init__(self, params: VehicleParams, U: float, dt: float,
                 noise: KalmanNoise | None = None, initial_std=DEFAULT_INITIAL_STD,
                 gate: float = DEFAULT_GATE):
        if not isinstance(params, VehicleParams):
            raise InputError("<argument>", "params", "a VehicleParams (afsmc.params."
                             "load_vehicle_params)", type(params).__name__)
        U = _speed(U)
        dt, std, gate = filter_settings(dt, initial_std, gate)
        if noise is not None and not isinstance(noise, KalmanNoise):
            raise InputError("<argument>", "noise", "a KalmanNoise (afsmc.design.KalmanNoise)",
                             type(noise).__name__)
        #: The linear filter's design at the origin: Qd, R and the trim target come from it.
        self.design: KalmanDesign = kalman_design(linear_model(params, U), dt,
                                                  noise or KalmanNoise())
        d = self.design
        self.vehicle = params
        self.U = U
        self._dt = dt
        self.gate = gate
        self.initial_std = tuple(std.tolist())
        self.substeps = max(1, math.ceil(dt / MAX_SUBSTEP - 1e-9))
        self._params = EkfParams(
            np.ascontiguousarray(coefficient_vector(params, U)),
            float(params.weight - params.buoyancy),
            float(params.x_G * params.weight - params.x_B * params.buoyancy),
            int(self.substeps), float(FD_STEP), np.ascontiguousarray(d.Qd),
            np.ascontiguousarray(d.R), std ** 2, gate)

    @property
    def dt(self) -> float:
        """The filter's period (s)."""
        return self._dt

    @property
    def params(self) -> EkfParams:
        """The compiled step's parameters."""
        return self._params

    @property
    def state_size(self) -> int:
        """Length of the state vector (flag, estimate, covariance, refusal runs, F, work
        space)."""
        return STATE_SIZE

    @property
    def trim_target(self) -> np.ndarray:
        """G_trim (3x2) of the *linear* model at U (:func:`afsmc.design.kalman.trim_target`
        of :func:`afsmc.models.linear_model`): [w_ss, theta_ss, u_ss] = G_trim [dZ, dM], the
        nonlinear trim to first order in the offsets. A writable copy: the navigation layer
        passes it to the kernel as it is, and a read-only array is another type to numba (a
        second compilation of the kernel for an ``offset_free`` run)."""
        return np.array(self.design.G_trim)

    def predict(self, s, u: float) -> tuple[np.ndarray, np.ndarray]:
        """The prediction's mean map and its Jacobian at ``s``: Phi(s, u) of (EKF-2) and F of
        (EKF-3), by the compiled code the step runs.

        Parameters
        ----------
        s : array_like (6,)
            The state [w, q, theta, z, dZ, dM] (m/s, rad/s, rad, m, N, N m).
        u : float
            The fin angle held over the period (rad).

        Returns
        -------
        s_next : ndarray (6,)
            Phi(s, u), the state a period later.
        F : ndarray (6, 6)
            dPhi/ds at s.

        Raises
        ------
        InputError
            For a state that is not 6 finite numbers, or a fin angle that is not finite.
        """
        sv = np.array(s, dtype=float).reshape(-1)
        if sv.shape != (N_S,) or not np.all(np.isfinite(sv)):
            raise InputError("<argument>", "s", "6 finite numbers [w, q, theta, z, dZ, dM]",
                             f"shape {sv.shape}")
        if isinstance(u, bool) or not isinstance(u, numbers.Real) or not math.isfinite(u):
            raise InputError("<argument>", "u", "a finite fin angle (rad)", repr(u))
        state = np.zeros(STATE_SIZE)
        state[S_X:S_X + N_S] = sv
        ekf_predict(self.params, float(u), float(self.dt), state)
        return state[S_X:S_X + N_S].copy(), jacobian_in(state)

    def describe(self) -> dict:
        """The filter's type, period, speed, vehicle, substeps, noise model, initial
        deviations and gate.

        Returns
        -------
        dict
        """
        return {"type": self.name, "dt": self.dt, "U": self.U, "vehicle": self.vehicle.name,
                "substeps": self.substeps, "gate": self.gate,
                "initial_std": list(self.initial_std),
                "noise": noise_settings(self.design.noise)}
